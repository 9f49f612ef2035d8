"""The compiled CPU compositor (``rasterizer.cpp``): built once per machine by torch's extension builder.

``scripts/setup.sh`` builds it (about a minute, g++ and ninja), into
``$TORCH_EXTENSIONS_DIR`` (``scripts/env.sh`` points it into the workspace's build
folder); later imports load the built library directly, in milliseconds. Where it
cannot be built, ``available()`` says why and the rasteriser keeps its PyTorch path.
"""

from __future__ import annotations

import fcntl
import functools
import hashlib
import importlib.util
import logging
import os
import sys
from pathlib import Path
from types import ModuleType
from typing import NamedTuple

import numpy as np
import torch

SOURCE = Path(__file__).with_name('rasterizer.cpp')
HEADERS = ('composite.h', 'projection.h', 'rays.h')
_LOG = logging.getLogger(__name__)


class NativeUnavailable(RuntimeError):
    """The compiled compositor could not be built or loaded here."""


_FLAGS = {'extra_cflags': ('-O3', '-fopenmp'), 'extra_ldflags': ('-fopenmp',)}


def _name() -> str:
    """The library's name, from its sources, headers, flags and torch version: a change to any is a new build."""
    parts = [SOURCE.with_name(f).read_bytes() for f in (SOURCE.name, *HEADERS)]
    parts += [repr(sorted(_FLAGS.items())).encode(), torch.__version__.encode()]
    return f'asr_rasterizer_{hashlib.sha256(b"".join(parts)).hexdigest()[:12]}'


def _import(name: str, library: Path) -> ModuleType:
    """The built library as a module, without torch's builder (no ninja run, no lock file)."""
    spec = importlib.util.spec_from_file_location(name, library)
    if spec is None or spec.loader is None:
        raise ImportError(f'{library} is not an extension module')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _build(name: str, build: Path) -> ModuleType:
    """Build under a lock the kernel drops when its holder dies, then import.

    torch's builder guards a build with a lock file that each load, even of a built
    library, creates and removes: a process killed meanwhile leaves it, and every later
    load waits on it for ever. Every build here holds ``build.flock`` first, so a lock
    file found under it was left by the dead, and is removed; so is a library a killed
    link left unloadable.
    """
    from torch.utils import cpp_extension  # noqa: PLC0415 - only when a build is needed

    build.mkdir(parents=True, exist_ok=True)
    library = build / f'{name}.so'
    with (build / 'build.flock').open('w') as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        if library.exists():
            try:
                return _import(name, library)  # built by another process while this one waited
            except ImportError:
                library.unlink()
        print(f'asr_mapping: compiling the native rasteriser into {build} (once per machine and version, about a '
              'minute)', file=sys.stderr, flush=True)
        (build / 'lock').unlink(missing_ok=True)
        return cpp_extension.load(name=name, sources=[str(SOURCE)], build_directory=str(build),
                                  extra_cflags=list(_FLAGS['extra_cflags']),
                                  extra_ldflags=list(_FLAGS['extra_ldflags']),
                                  verbose=bool(os.environ.get('ASR_NATIVE_VERBOSE')))


@functools.cache
def _library() -> ModuleType | str:
    from torch.utils import cpp_extension  # noqa: PLC0415 - only when the native path is used

    name = _name()
    build = Path(cpp_extension._get_build_directory(name, verbose=False))
    library = build / f'{name}.so'
    try:
        if library.exists():
            try:
                return _import(name, library)
            except ImportError:
                pass  # a killed link left it broken: rebuilt
        return _build(name, build)
    except Exception as error:  # noqa: BLE001 - no compiler, no ninja, a failed build: whatever stops it, fall back
        first_line = str(error).splitlines()[0] if str(error) else type(error).__name__
        reason = f'the native rasteriser could not be built ({first_line}; ASR_NATIVE_VERBOSE=1 shows the compiler)'
        _LOG.warning('%s; rendering on the CPU falls back to the PyTorch rasteriser', reason)
        return reason


def load() -> ModuleType:
    """The compiled module; raises NativeUnavailable with the reason when it cannot be built."""
    library = _library()
    if isinstance(library, str):
        raise NativeUnavailable(library)
    return library


def available() -> bool:
    """Whether the compiled compositor is built and loads (builds it on the first call)."""
    return not isinstance(_library(), str)


class Layout(NamedTuple):
    """Images the splats are composited into: ``cameras`` images of ``width`` x ``height``."""

    cameras: int
    width: int
    height: int


class _Composite(torch.autograd.Function):
    """Front-to-back compositing per 16x16 tile; gradients to centres, conics, opacities and features."""

    @staticmethod
    def forward(ctx, centres, conics, opacities, features, half, camera, order, layout: Layout):
        out, *binning = load().forward(centres, conics, opacities, features, half, camera, order, *layout)
        ctx.save_for_backward(centres, conics, opacities, features, half, *binning)
        ctx.layout = layout
        return out

    @staticmethod
    def backward(ctx, grad_out):
        centres, conics, opacities, features, half, offsets, tile_list, transmittance, last = ctx.saved_tensors
        entries = load().backward(grad_out, centres, conics, opacities, features, half, offsets, tile_list,
                                  transmittance, last, *ctx.layout)
        grads = torch.zeros(len(centres), entries.shape[1], dtype=entries.dtype).index_add_(0, tile_list, entries)
        return grads[:, 0:2], grads[:, 2:5], grads[:, 5], grads[:, 6:], None, None, None, None


class Projected(NamedTuple):
    """One camera's splats; gradients flow to the surfels through the first four."""

    centres: torch.Tensor  # (M, 2)
    conics: torch.Tensor  # (M, 3)
    opacities: torch.Tensor  # (M,)
    features: torch.Tensor  # (M, 9): colour, depth, confidence, normal, one
    half: torch.Tensor  # (M,) int64: pixel box half-size
    depths: torch.Tensor  # (M,)


class _Project(torch.autograd.Function):
    """EWA projection of surfels into one camera (no gradient to the camera)."""

    @staticmethod
    def forward(ctx, means, quaternions, scales, colours, opacities, confidences, rotation, position, camera):
        intrinsics, width, height, near, dilation = camera
        *splats, ids = load().project(means, quaternions, scales, colours, opacities, confidences, rotation, position,
                                      intrinsics, width, height, near, dilation)
        ctx.save_for_backward(means, quaternions, scales, colours, opacities, confidences, rotation, position, ids)
        ctx.camera = camera
        ctx.mark_non_differentiable(splats[4], splats[5])
        return tuple(splats)

    @staticmethod
    def backward(ctx, g_centres, g_conics, g_opacities, g_features, _half, _depths):
        *surfels, rotation, position, ids = ctx.saved_tensors
        intrinsics, width, height, _near, dilation = ctx.camera
        rows = len(ids)
        zeros = surfels[0].new_zeros
        g_centres = zeros(rows, 2) if g_centres is None else g_centres
        g_conics = zeros(rows, 3) if g_conics is None else g_conics
        g_opacities = zeros(rows) if g_opacities is None else g_opacities
        g_features = zeros(rows, 9) if g_features is None else g_features
        grads = load().project_backward(*surfels, rotation, position, intrinsics, width, height, dilation, ids,
                                        g_centres, g_conics, g_opacities, g_features)
        return (*grads, None, None, None)


def project(means: torch.Tensor, quaternions: torch.Tensor, scales: torch.Tensor, colours: torch.Tensor,
            opacities: torch.Tensor, confidences: torch.Tensor, *, rotation: torch.Tensor, position: torch.Tensor,
            intrinsics: torch.Tensor, width: int, height: int, near: float, dilation: float) -> Projected:
    """The splats of the surfels one camera sees, differentiable in every surfel field (hand-written gradients)."""
    return Projected(*_Project.apply(means, quaternions, scales, colours, opacities, confidences, rotation, position,
                                     (intrinsics, width, height, near, dilation)))


def composite(centres: torch.Tensor, conics: torch.Tensor, opacities: torch.Tensor, features: torch.Tensor, *,
              half: torch.Tensor, camera: torch.Tensor, order: torch.Tensor, layout: Layout) -> torch.Tensor:
    """Sum of w_i f_i per pixel, (cameras x height x width, F), differentiable in the float inputs.

    ``half``: each splat's pixel box half-size (alpha below 1/255 outside it); ``camera``:
    its image; ``order``: the splats front to back.
    """
    return _Composite.apply(centres, conics, opacities, features, half, camera, order, layout)


def render(means: torch.Tensor, quaternions: torch.Tensor, scales: torch.Tensor, colours: torch.Tensor,
           opacities: torch.Tensor, confidences: torch.Tensor, *, rotations: torch.Tensor, positions: torch.Tensor,
           intrinsics: torch.Tensor, layout: Layout, near: float, dilation: float) -> torch.Tensor:
    """Project and composite without gradients: (cameras x height x width, 9) sums of w_i f_i.

    ``rotations`` (C, 3, 3) and ``positions`` (C, 3): optical frames in the world;
    ``intrinsics`` (C, 4): fx, fy, cx, cy.
    """
    return load().render(means, quaternions, scales, colours, opacities, confidences, rotations, positions,
                         intrinsics, layout.width, layout.height, near, dilation)


class MarchedRays(NamedTuple):
    """Per camera: frontier voxels seen, the exploration term; and the (camera, ROI) pairs reached, sorted."""

    frontiers: np.ndarray
    unexplored: np.ndarray
    cameras: np.ndarray
    roi_ids: np.ndarray


def march(*, states: np.ndarray, frontier: np.ndarray, roi_id: np.ndarray, shape: tuple[int, int, int],
          origin: np.ndarray, resolution: float, directions: np.ndarray, origins: np.ndarray, t: np.ndarray,
          surface: np.ndarray, volume: bool) -> MarchedRays:
    """Viewpoint scoring's rays (asr_mapping.scoring's reference, sample for sample) in native code.

    ``states``, ``frontier``, ``roi_id``: flat grids with one extra "outside" cell;
    ``directions`` (C, R, 3): world ray directions with unit optical z; ``t``: the sample
    depths; ``surface`` (C, R): the mapped surface's depth along each ray (inf: none).
    """
    frontiers, unexplored, ids, counts = load().march(
        torch.from_numpy(np.ascontiguousarray(states, dtype=np.int8)), torch.from_numpy(frontier),
        torch.from_numpy(roi_id), [int(n) for n in shape], [float(v) for v in origin], float(resolution),
        torch.from_numpy(directions), torch.from_numpy(origins), torch.from_numpy(t),
        torch.from_numpy(np.ascontiguousarray(surface, dtype=np.float32)), volume)
    cameras = np.repeat(np.arange(len(counts)), counts.numpy())
    return MarchedRays(frontiers.numpy(), unexplored.numpy(), cameras, ids.numpy())
