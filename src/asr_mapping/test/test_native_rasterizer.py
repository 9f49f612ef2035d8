"""The compiled CPU compositor against the PyTorch reference: renders, gradients, bad inputs, the early stop."""

from __future__ import annotations

import pytest
import torch

from asr_mapping import native
from asr_mapping.rasterizer import Backend, Camera, Render, Surfels, rasterize, rasterize_many

REFERENCE, NATIVE = Backend.REFERENCE, Backend.NATIVE


def scene(n: int, seed: int, *, dtype=torch.float32, spread: float = 1.0) -> Surfels:
    """Random surfels in front of the camera, of a few pixels to tens of pixels across."""
    g = torch.Generator().manual_seed(seed)
    means = torch.stack([(torch.rand(n, generator=g) * 2 - 1) * spread,
                         (torch.rand(n, generator=g) * 1.5 - 0.75) * spread, torch.rand(n, generator=g) * 3 + 1.0], 1)
    surfels = Surfels(means, torch.randn(n, 4, generator=g), torch.rand(n, 2, generator=g) * 0.08 + 0.005,
                      torch.rand(n, 3, generator=g), torch.rand(n, generator=g) * 0.95 + 0.05,
                      torch.rand(n, generator=g))
    return Surfels(*(field.to(dtype) for field in surfels))


def cameras(width: int, height: int, *, dtype=torch.float32) -> list[Camera]:
    f = 0.8 * width
    turned = torch.tensor([[0.98, 0.0, 0.199], [0.0, 1.0, 0.0], [-0.199, 0.0, 0.98]], dtype=dtype)
    base = Camera(width, height, f, f, (width - 1) / 2, (height - 1) / 2, torch.eye(3, dtype=dtype),
                  torch.zeros(3, dtype=dtype))
    return [base, base._replace(rotation=turned), base._replace(position=torch.tensor([0.2, -0.1, -0.5], dtype=dtype))]


def maps(render: Render) -> torch.Tensor:
    return torch.cat([render.colour, render.depth[..., None], render.opacity[..., None],
                      render.confidence[..., None], render.normal], -1)


def gradients(surfels: Surfels, views: list[Camera], weights: torch.Tensor) -> list[list[torch.Tensor]]:
    """The gradients of each surfel field of a weighted sum of the renders' maps: the reference's, then ours."""
    grads = []
    for backend in (REFERENCE, NATIVE):
        leaves = [field.clone().requires_grad_(True) for field in surfels]
        (maps(rasterize_many(Surfels(*leaves), views, backend=backend)) * weights).sum().backward()
        grads.append([leaf.grad for leaf in leaves])
    return grads


def both(surfels: Surfels, views: list[Camera]) -> tuple[torch.Tensor, torch.Tensor]:
    with torch.no_grad():
        return tuple(maps(rasterize_many(surfels, views, backend=b)) for b in (REFERENCE, NATIVE))


@pytest.mark.parametrize(('seed', 'count', 'width', 'height'), [(0, 500, 40, 30), (1, 3000, 64, 48), (2, 8000, 37, 53)])
def test_the_native_render_matches_the_reference_to_1e_5(seed: int, count: int, width: int, height: int) -> None:
    reference, ours = both(scene(count, seed), cameras(width, height))
    assert reference[..., 4].mean() > 0.3  # the images are far from empty
    assert (reference - ours).abs().max() < 1e-5


def many_cameras(width: int, height: int) -> list[Camera]:
    """More cameras than the native render's camera-by-camera threshold (4 per thread) on this machine."""
    count = 4 * torch.get_num_threads() + 1
    views = cameras(width, height)
    return [views[k % 3]._replace(position=views[k % 3].position + torch.tensor([0.03 * k, -0.02 * k, 0.01 * k]))
            for k in range(count)]


# (Seed 4 has pixels whose transmittance crosses the 1e-4 stop within float rounding: there the
# backends differ by one splat's weight, below 2e-4, in the one-camera path as well.)
@pytest.mark.parametrize('seed', [3, 5])
def test_a_render_of_many_cameras_at_once_matches_the_reference_and_each_camera_alone(seed: int) -> None:
    surfels, views = scene(4000, seed), many_cameras(36, 28)
    reference, ours = both(surfels, views)
    with torch.no_grad():
        alone = torch.cat([maps(rasterize_many(surfels, [view], backend=NATIVE)) for view in views])
    assert reference[..., 4].mean() > 0.3
    assert (reference - ours).abs().max() < 1e-5
    assert torch.equal(ours, alone)  # the same splats, lists and sums, camera by camera


def test_the_native_gradients_match_the_reference_autograd() -> None:
    surfels = scene(400, seed=3, dtype=torch.float64)
    views = cameras(33, 27, dtype=torch.float64)
    weights = torch.rand(3, 27, 33, 9, generator=torch.Generator().manual_seed(4), dtype=torch.float64)
    grads = gradients(surfels, views, weights)
    for reference, ours in zip(*grads):
        assert reference.abs().max() > 0
        assert torch.allclose(ours, reference, rtol=1e-7, atol=1e-9 * float(reference.abs().max()))


def test_the_native_compositor_passes_gradcheck() -> None:
    surfels = scene(6, seed=5, dtype=torch.float64, spread=0.3)
    view = cameras(12, 10, dtype=torch.float64)[0]
    weights = torch.rand(10, 12, 9, generator=torch.Generator().manual_seed(6), dtype=torch.float64)

    def loss(means, scales, colours, opacities):
        render = rasterize(surfels._replace(means=means, scales=scales, colours=colours, opacities=opacities), view,
                           backend=NATIVE)
        return (maps(render) * weights).sum()

    inputs = tuple(t.clone().requires_grad_(True)
                   for t in (surfels.means, surfels.scales, surfels.colours, surfels.opacities))
    assert torch.autograd.gradcheck(loss, inputs, eps=1e-6, atol=1e-5, rtol=1e-4)


def test_a_stack_of_opaque_surfels_stops_before_the_transmittance_falls_below_1e_4() -> None:
    # Three surfels on the axis, alpha 0.985 at the centre pixel: after two the transmittance
    # is 2.25e-4, the third would take it to 3.4e-6, so it does not count (3DGS's rule).
    n = 3
    surfels = Surfels(torch.tensor([[0.0, 0.0, 2.0 + 0.1 * k] for k in range(n)], dtype=torch.float64),
                      torch.tensor([[1.0, 0.0, 0.0, 0.0]] * n, dtype=torch.float64),
                      torch.full((n, 2), 0.2, dtype=torch.float64), torch.eye(3, dtype=torch.float64),
                      torch.full((n,), 0.985, dtype=torch.float64), torch.ones(n, dtype=torch.float64))
    view = Camera(25, 21, 20.0, 20.0, 12.0, 10.0, torch.eye(3, dtype=torch.float64),
                  torch.zeros(3, dtype=torch.float64))
    for backend in (REFERENCE, NATIVE):
        with torch.no_grad():
            render = rasterize(surfels, view, backend=backend)
        assert float(render.opacity[10, 12]) == pytest.approx(1 - 0.015**2, abs=1e-12)
        assert float(render.colour[10, 12, 2]) == 0.0  # the third surfel (blue) is not composited


def test_surfels_behind_a_tile_that_stopped_get_no_gradient_and_the_rest_match_the_reference() -> None:
    # Five wide surfels, alpha about 0.95 over the whole 16x16 image (one tile): every pixel's
    # transmittance is 1.4e-4 after three and would be 7e-6 after the fourth, so each stops there,
    # the last two are never composited, and the backward pass skips them.
    n = 5
    surfels = Surfels(torch.tensor([[0.01 * k, -0.01 * k, 2.0 + 0.1 * k] for k in range(n)], dtype=torch.float64),
                      torch.tensor([[1.0, 0.0, 0.0, 0.0]] * n, dtype=torch.float64),
                      torch.full((n, 2), 10.0, dtype=torch.float64), torch.rand(n, 3, dtype=torch.float64),
                      torch.full((n,), 0.95, dtype=torch.float64), torch.ones(n, dtype=torch.float64))
    view = Camera(16, 16, 16.0, 16.0, 7.5, 7.5, torch.eye(3, dtype=torch.float64), torch.zeros(3, dtype=torch.float64))
    weights = torch.rand(1, 16, 16, 9, generator=torch.Generator().manual_seed(7), dtype=torch.float64)
    grads = gradients(surfels, [view], weights)
    for reference, ours in zip(*grads):
        assert torch.allclose(ours, reference, rtol=1e-7, atol=1e-9 * float(reference.abs().max()))
    means, colours = grads[1][0], grads[1][3]
    assert colours[:3].abs().min() > 0 and means[:3].abs().max() > 0
    assert torch.count_nonzero(colours[3:]) == 0 and torch.count_nonzero(means[3:]) == 0


def test_an_empty_map_renders_empty_on_both() -> None:
    empty = Surfels(torch.zeros(0, 3), torch.zeros(0, 4), torch.zeros(0, 2), torch.zeros(0, 3), torch.zeros(0),
                    torch.zeros(0))
    for views in (cameras(20, 20), many_cameras(20, 20)):
        reference, ours = both(empty, views)
        assert torch.equal(reference, ours) and not ours.any()


def test_a_camera_that_sees_no_surfel_renders_empty_on_both() -> None:
    surfels = scene(200, seed=7)
    away = [c._replace(rotation=-c.rotation) for c in cameras(20, 18)]  # looking the other way
    reference, ours = both(surfels, away)
    assert torch.equal(reference, ours) and not ours.any()


def test_nan_means_and_zero_scales_give_the_same_result_on_both() -> None:
    surfels = scene(1500, seed=8)
    means, scales = surfels.means.clone(), surfels.scales.clone()
    means[::7] = float('nan')
    scales[::5] = 0.0
    for views in (cameras(30, 30), many_cameras(30, 30)):
        reference, ours = both(surfels._replace(means=means, scales=scales), views)
        assert torch.isfinite(ours).all()
        assert (reference - ours).abs().max() < 1e-5


def test_the_native_backend_refuses_a_device_other_than_the_cpu() -> None:
    surfels = Surfels(*(field.to('meta') for field in scene(5, seed=9)))
    view = cameras(8, 8)[0]
    with pytest.raises(ValueError, match='runs on the CPU, not on meta'):
        rasterize(surfels, view._replace(rotation=view.rotation.to('meta'), position=view.position.to('meta')),
                  backend=NATIVE)


def test_auto_picks_the_native_compositor_on_the_cpu_here() -> None:
    assert native.available()  # the set-up builds it; on a machine without a compiler AUTO falls back


def test_without_a_compiler_auto_falls_back_to_the_reference_and_native_says_why(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv('TORCH_EXTENSIONS_DIR', str(tmp_path))  # nothing built here yet
    monkeypatch.setenv('CXX', str(tmp_path / 'no-such-compiler'))
    native._library.cache_clear()
    try:
        assert not native.available()
        surfels, view = scene(50, seed=10), cameras(16, 16)[0]
        with torch.no_grad():
            auto = maps(rasterize(surfels, view))
            reference = maps(rasterize(surfels, view, backend=REFERENCE))
        assert torch.equal(auto, reference)
        with pytest.raises(native.NativeUnavailable, match='the native rasteriser could not be built'):
            rasterize(surfels, view, backend=NATIVE)
    finally:
        native._library.cache_clear()


@pytest.mark.parametrize('count', [3, 300])  # below and above the size where the depth order is a radix sort
def test_surfels_at_one_depth_composite_in_their_order(count: int) -> None:
    """Equal depths keep the surfels' order (a stable sort): the first opaque one in the list is the one seen.
    (The reference's torch.argsort does not promise a stable order, so it is not compared here.)"""
    colours = torch.rand(count, 3, generator=torch.Generator().manual_seed(count))
    colours[0], colours[1] = torch.tensor([1.0, 0.0, 0.0]), torch.tensor([0.0, 1.0, 0.0])
    surfels = Surfels(torch.tensor([[0.0, 0.0, 2.0]]).repeat(count, 1), torch.tensor([[1.0, 0.0, 0.0, 0.0]]).repeat(
        count, 1), torch.full((count, 2), 0.2), colours, torch.full((count,), 0.99), torch.ones(count))
    for first in (0, 1):
        order = torch.tensor([first, 1 - first, *range(2, count)])
        with torch.no_grad():
            ours = maps(rasterize_many(Surfels(*(field[order] for field in surfels)), cameras(24, 24)[:1],
                                       backend=NATIVE))
        centre = ours.reshape(24, 24, -1)[12, 12, :3]
        assert centre[first] > 0.9 and centre[1 - first] < 0.1
