"""The tile rasteriser against a brute-force per-pixel reference, finite-difference gradients, geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from asr_mapping.rasterizer import (
    ALPHA_MAX,
    ALPHA_MIN,
    T_MIN,
    Backend,
    Camera,
    Surfels,
    project,
    rasterize,
    rasterize_many,
)


@pytest.fixture(autouse=True)
def float64():
    """These tests compare to 1e-9 and check gradients numerically: float64, restored afterwards."""
    previous = torch.get_default_dtype()
    torch.set_default_dtype(torch.float64)
    yield
    torch.set_default_dtype(previous)


def camera(width: int = 24, height: int = 20, f: float = 20.0) -> Camera:
    return Camera(width, height, f, f, (width - 1) / 2, (height - 1) / 2, torch.eye(3), torch.zeros(3))


def random_surfels(n: int, seed: int) -> Surfels:
    g = torch.Generator().manual_seed(seed)
    means = torch.stack([torch.rand(n, generator=g) * 1.6 - 0.8, torch.rand(n, generator=g) * 1.2 - 0.6,
                         torch.rand(n, generator=g) * 2 + 1.5], 1)
    return Surfels(means, torch.randn(n, 4, generator=g), torch.rand(n, 2, generator=g) * 0.15 + 0.05,
                   torch.rand(n, 3, generator=g), torch.rand(n, generator=g) * 0.5 + 0.3, torch.rand(n, generator=g))


def brute_force(surfels: Surfels, cam: Camera) -> np.ndarray:
    """Per pixel, every surfel in depth order, in plain floats: (H, W, 3 + 1 + 1 + 3 + 1)."""
    p = project(surfels, cam)
    order = np.argsort(p.depths.numpy())
    features = np.concatenate([surfels.colours.numpy(), p.depths.numpy()[:, None],
                               surfels.confidences.numpy()[:, None], p.normals.numpy()], 1)
    out = np.zeros((cam.height, cam.width, 9))
    for row in range(cam.height):
        for col in range(cam.width):
            transmittance = 1.0
            for i in order:
                if not p.visible[i]:
                    continue
                dx, dy = col - float(p.centres[i, 0]), row - float(p.centres[i, 1])
                a, b, c = (float(v) for v in p.conics[i])
                alpha = min(ALPHA_MAX, float(surfels.opacities[i]) *
                            math.exp(min(0.0, -0.5 * (a * dx * dx + 2 * b * dx * dy + c * dy * dy))))
                if alpha < ALPHA_MIN:
                    continue
                if transmittance * (1.0 - alpha) < T_MIN:
                    break
                out[row, col, :8] += transmittance * alpha * features[i]
                out[row, col, 8] += transmittance * alpha
                transmittance *= 1.0 - alpha
    return out


BACKENDS = [Backend.REFERENCE, Backend.NATIVE]


@pytest.mark.parametrize('backend', BACKENDS)
@pytest.mark.parametrize('seed', [4, 8, 16])
def test_the_render_matches_the_brute_force_reference(seed: int, backend: Backend) -> None:
    surfels, cam = random_surfels(12, seed=seed), camera()
    with torch.no_grad():
        render = rasterize(surfels, cam, backend=backend)
    reference = brute_force(surfels, cam)
    ours = torch.cat([render.colour, render.depth[..., None], render.confidence[..., None], render.normal,
                      render.opacity[..., None]], -1).numpy()
    assert reference[..., 8].max() > 0.5  # the surfels are in view
    assert np.abs(ours - reference).max() < 1e-9


@pytest.mark.parametrize('backend', BACKENDS)
def test_gradients_match_finite_differences(backend: Backend) -> None:
    base = random_surfels(4, seed=3)
    cam = camera(12, 10, f=10.0)
    weights = torch.rand(10, 12, 9, generator=torch.Generator().manual_seed(0))

    def loss(means, quaternions, scales, colours, opacities):
        r = rasterize(Surfels(means, quaternions, scales, colours, opacities, base.confidences), cam, backend=backend)
        maps = torch.cat([r.colour, r.depth[..., None], r.confidence[..., None], r.normal, r.opacity[..., None]], -1)
        return (maps * weights).sum()

    inputs = tuple(t.clone().requires_grad_(True)
                   for t in (base.means, base.quaternions, base.scales, base.colours, base.opacities))
    assert torch.autograd.gradcheck(loss, inputs, eps=1e-6, atol=1e-5, rtol=1e-4)


def test_a_single_surfel_renders_where_projection_says() -> None:
    cam = camera(64, 48, f=50.0)
    facing = torch.tensor([[1.0, 0.0, 0.0, 0.0]])  # normal along +z: faces the camera looking along +z
    s, z = 0.08, 2.0
    surfel = Surfels(torch.tensor([[0.41, -0.21, z]]), facing, torch.tensor([[s, s]]), torch.tensor([[1.0, 0.5, 0.25]]),
                     torch.tensor([0.8]), torch.tensor([1.0]))
    with torch.no_grad():
        render = rasterize(surfel, cam)
    u, v = 50.0 * 0.41 / z + cam.cx, 50.0 * -0.21 / z + cam.cy  # (41.75, 18.25): no ties
    peak = np.unravel_index(int(render.opacity.argmax()), render.opacity.shape)
    assert (peak[1], peak[0]) == (round(u), round(v))
    sigma = math.sqrt((50.0 * s / z) ** 2 + 0.3)  # the projected scale plus the dilation
    col = round(u) + 2
    expected = 0.8 * math.exp(-0.5 * ((col - u) ** 2 + (round(v) - v) ** 2) / sigma**2)
    assert float(render.opacity[round(v), col]) == pytest.approx(expected, rel=1e-6)
    assert float(render.depth[round(v), round(u)] / render.opacity[round(v), round(u)]) == pytest.approx(z)
    assert torch.allclose(render.normal[round(v), round(u)] / render.opacity[round(v), round(u)],
                          torch.tensor([0.0, 0.0, -1.0]))


def test_the_nearer_opaque_surfel_hides_the_farther() -> None:
    cam = camera(17, 17, f=20.0)  # the principal point falls on pixel (8, 8)
    facing = torch.tensor([[1.0, 0.0, 0.0, 0.0]] * 2)
    surfels = Surfels(torch.tensor([[0.0, 0.0, 3.0], [0.0, 0.0, 1.5]]), facing, torch.full((2, 2), 0.5),
                      torch.tensor([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), torch.tensor([1.0, 1.0]), torch.ones(2))
    with torch.no_grad():
        render = rasterize(surfels, cam)
    centre = render.colour[8, 8]
    assert centre[2] == pytest.approx(ALPHA_MAX) and centre[0] == pytest.approx(ALPHA_MAX * (1 - ALPHA_MAX))


def test_surfels_behind_the_camera_are_invisible() -> None:
    surfels = random_surfels(5, seed=1)
    behind = surfels._replace(means=surfels.means * torch.tensor([1.0, 1.0, -1.0]))
    assert not project(behind, camera()).visible.any()


def test_a_batch_of_cameras_renders_as_each_camera_alone() -> None:
    surfels = random_surfels(30, seed=5)
    turned = torch.tensor([[0.9950042, 0.0, 0.0998334], [0.0, 1.0, 0.0], [-0.0998334, 0.0, 0.9950042]])
    cameras = [camera(), camera()._replace(rotation=turned), camera()._replace(position=torch.tensor([0.1, 0.0, -0.3]))]
    with torch.no_grad():
        batch = rasterize_many(surfels, cameras)
        for k, cam in enumerate(cameras):
            alone = rasterize(surfels, cam)
            for together, single in zip(batch, alone):
                assert torch.allclose(together[k], single, atol=1e-12)
    assert not torch.allclose(batch.colour[0], batch.colour[1])
