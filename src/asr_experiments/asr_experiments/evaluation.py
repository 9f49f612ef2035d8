"""Methods x scenes x seeds in the headless runner, and the paper's Table I from the episodes.

Each job runs one episode without a bag and measures its final map against the
simulated scene on test views kept away from the trajectory. Jobs run in worker
processes, each with its share of the cores.

Methods: the four baselines, and the learned policy with its ablations, each from its own
model file ``<method>.pt`` in a checkpoints folder (by default the package's shipped one);
``learned_no_topology`` runs on the 2-D Voronoi graphs (skeleton:graph_kind:=voronoi2d, and the policy node's
graph_kind with it, which the node checks its model against).
``fisherrf`` has the skeleton ask the scoring for the information gain it scores by
(skeleton:information_gain:=true).
``check_jobs`` refuses a learned method whose model file is missing or does not fit it
before any episode starts.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Iterable, NamedTuple

import numpy as np

from asr_common.errors import ConfigError
from asr_experiments.episode_bag import NoBag
from asr_experiments.headless import Settings, episode_policy, load_settings, run_episode
from asr_experiments.paired import REFERENCE, paired_differences
from asr_policy.learned.shipped import shipped_checkpoints
from asr_policy.policies import LEARNED, PolicyName
from asr_sim_bridge.params import bridge_config
from asr_sim_bridge.sim.builtin_scenes import BUILTIN_SCENES
from asr_sim_bridge.sim.scene import Scene
from asr_sim_bridge.sim.world import camera_model, load_scene

COVERAGE_TARGET = 0.9  # the frames' coverage at which paths are compared (path_to_coverage)
COVERAGE_FRAMES = 200  # the frames after which coverages are compared (coverage_at_frames), beside a longer budget
COUNTS = ('episodes', 'complete', 'coverage_reached')  # episodes, and those complete or reaching COVERAGE_TARGET
COLUMNS = ('method', *COUNTS, 'frames', 'path_length', 'episode_return', 'psnr', 'ssim', 'lpips', 'depth_mae',
           'coverage', 'coverage_at_frames', 'path_to_coverage', 'completeness', 'decision_time')
# Each method minus the expert on the same episodes (asr_experiments.paired): the mean and its 95 % half-width.
PAIRED = {'path_length': ('path_difference', 'path_difference_ci95'),
          'completeness': ('completeness_difference', 'completeness_difference_ci95'),
          'path_to_coverage': ('coverage_path_difference', 'coverage_path_difference_ci95')}
HEADINGS = {'method': 'Method', 'episodes': 'Episodes', 'complete': 'Completed', 'frames': 'Frames',
            'path_length': 'Len. (m)', 'episode_return': 'Return', 'psnr': 'PSNR', 'ssim': 'SSIM', 'lpips': 'LPIPS',
            'depth_mae': 'DMAE (m)', 'coverage': 'Cov.', 'completeness': 'Comp.', 'decision_time': 'Tve (s)',
            'coverage_reached': f'Cov. {COVERAGE_TARGET:g} reached',
            'coverage_at_frames': f'Cov. at {COVERAGE_FRAMES} frames',
            'path_to_coverage': f'Len. to Cov. {COVERAGE_TARGET:g} (m)',
            'path_difference': f'Len. - {REFERENCE} (m)', 'completeness_difference': f'Comp. - {REFERENCE}',
            'coverage_path_difference': f'Len. to Cov. {COVERAGE_TARGET:g} - {REFERENCE} (m)'}


class LearnedMethod(NamedTuple):
    """A learned method: its extra settings and what its model file must have been trained with."""

    overrides: tuple[str, ...] = ()
    injection: bool = True  # the BEV injection branch
    mmd: bool | None = True  # the MMD term (None: either; without injection it is 0 anyway)


BASELINES = tuple(p.value for p in PolicyName)
LEARNED_METHODS = {
    'learned': LearnedMethod(),
    'learned_no_injection': LearnedMethod(injection=False, mmd=None),
    'learned_no_topology': LearnedMethod(overrides=('skeleton:graph_kind:=voronoi2d',
                                                    'policy:graph_kind:=voronoi2d')),
    'learned_no_mmd': LearnedMethod(mmd=False),
}
METHODS = (*BASELINES, *LEARNED_METHODS)
BASELINE_OVERRIDES = {PolicyName.FISHERRF.value: ('skeleton:information_gain:=true',)}


def method_overrides(method: str, checkpoints: Path) -> tuple[str, ...]:
    """The settings that make ``method``: its policy and, for a learned one, its model file and skeleton."""
    if method not in LEARNED_METHODS:
        return (f'policy:policy:={method}', *BASELINE_OVERRIDES.get(method, ()))
    model = (Path(checkpoints) / f'{method}.pt').absolute()
    return (f'policy:policy:={LEARNED}', f'policy:checkpoint:={model}', *LEARNED_METHODS[method].overrides)


class Job(NamedTuple):
    method: str
    scene: str
    scene_seed: int
    run_seed: int  # the policy's and the candidate sampling's seed
    overrides: tuple[str, ...]  # the method's (method_overrides), then the run's
    views: int
    lpips: tuple[str, str] | None  # trunk and heads weights


class EpisodeRow(NamedTuple):
    method: str
    scene: str
    scene_seed: int
    run_seed: int
    frames: int
    complete: bool
    path_length: float
    episode_return: float  # the sum of eq. (1)'s rewards over the decisions
    psnr: float
    ssim: float
    lpips: float | None
    depth_mae: float
    coverage: float  # of the observable surface, by the frames' own depth points
    completeness: float
    decision_time: float
    wall_seconds: float
    path_to_coverage: float | None = None  # along the frames to coverage COVERAGE_TARGET; None if not reached
    coverage_at_frames: float | None = None  # after the first COVERAGE_FRAMES frames (all of a shorter episode's)


def jobs(methods: Iterable[str], *, scene: str, scene_seeds: Iterable[int], run_seeds: Iterable[int],
         overrides: Iterable[str] = (), views: int = 20, lpips: tuple[str, str] | None = None,
         checkpoints: Path | None = None) -> list[Job]:
    """Every method on every scene and run seed; learned methods' model files from ``checkpoints``."""
    folder = checkpoints or shipped_checkpoints()
    return [Job(method=method, scene=scene, scene_seed=scene_seed, run_seed=run_seed,
                overrides=(*method_overrides(method, folder), *overrides), views=views, lpips=lpips)
            for scene_seed in scene_seeds for run_seed in run_seeds for method in methods]


def job_settings(job: Job) -> Settings:
    """The four nodes' settings of ``job``'s episode."""
    return load_settings([f'sim_bridge:scene:={job.scene}', f'sim_bridge:seed:={job.scene_seed}',
                          f'policy:seed:={job.run_seed}', f'skeleton:seed:={job.run_seed}',
                          f'sim_bridge:episode_id:={episode_id(job)}', *job.overrides])


def episode_id(job: Job) -> str:
    return f'{job.method}_{job.scene_seed}_{job.run_seed}'


def check_jobs(all_jobs: Iterable[Job]) -> None:
    """ConfigError (or CheckpointError) in one sentence for a learned method whose model file is missing,
    unusable, trained on another graph kind than its skeleton's, or trained without what the method needs."""
    for job in {j.method: j for j in all_jobs if j.method in LEARNED_METHODS}.values():
        settings = job_settings(job)
        model, method = Path(settings.policy['checkpoint']), LEARNED_METHODS[job.method]
        if not model.is_file():
            raise ConfigError(f"Method '{job.method}' needs the model file '{model}', which does not exist; "
                              f'give the folder that holds {job.method}.pt with --checkpoints.')
        checkpoint = episode_policy(settings).checkpoint  # the policy's own checks: format, layout, graph kind
        trained = {'BEV injection': checkpoint.network.bev_injection, 'the MMD term': checkpoint.mmd}
        wanted = {'BEV injection': method.injection, 'the MMD term': method.mmd}
        for what, value in trained.items():
            if wanted[what] is not None and value != wanted[what]:
                raise ConfigError(f"Method '{job.method}' needs a model trained {_with(wanted[what])} {what}, "
                                  f"but '{model}' was trained {_with(value)} it.")


def job_scene(job: Job) -> Scene:
    """The scene a job's bridge loads: its scene and seed, a mesh file made a scene by the bridge's options."""
    bridge = job_settings(job).sim_bridge
    return load_scene(bridge['scene'], seed=bridge['seed'], mesh=bridge_config(bridge).mesh)


def view_side(job: Job) -> int:
    """The side of a job's square test images: its frames' height (64 in the reduced profile, else 512)."""
    return camera_model(bridge_config(job_settings(job).sim_bridge)).intrinsics.height


def mesh_scene_notes(job: Job) -> tuple[str, ...]:
    """Load a job's mesh-file scene once, so that an unusable file is refused before any episode; what loading
    it repaired or changed (nothing for a built-in scene)."""
    return () if job.scene in BUILTIN_SCENES else job_scene(job).notes


def _with(flag: bool) -> str:
    return 'with' if flag else 'without'


class EpisodeFacts(NamedTuple):
    """What an episode's row is measured from, whether it ran headless or over DDS."""

    frames: int
    terminal: bool
    path_length: float
    records: list  # decision records
    poses: list  # the camera pose of each frame (asr_common.geometry.Pose)
    surfels: object  # the final map (asr_mapping Surfels)
    wall_seconds: float


def run_job(job: Job) -> EpisodeRow:
    """One episode and its metrics (in a worker process or Ray task, whose thread count the engine set)."""
    summary = run_episode(job_settings(job), sink=NoBag())
    return episode_row(job, EpisodeFacts(frames=summary.frames, terminal=summary.terminal,
                                         path_length=summary.path_length, records=summary.records,
                                         poses=summary.poses, surfels=summary.surfels,
                                         wall_seconds=summary.wall_seconds), scene=summary.world)


def episode_row(job: Job, facts: EpisodeFacts, *, scene) -> EpisodeRow:
    """The metrics of ``job``'s episode: its map on test views kept away from its trajectory, in ``scene``."""
    from asr_experiments.coverage import frames_coverage, path_to_share  # noqa: PLC0415
    from asr_experiments.lpips import Lpips  # noqa: PLC0415
    from asr_experiments.map_quality import sample_test_views  # noqa: PLC0415
    from asr_experiments.novel_views import evaluate  # noqa: PLC0415
    trajectory = np.array([p.position for p in facts.poses]).reshape(-1, 3)
    views = sample_test_views(scene.free_space, job.views, seed=job.scene_seed, trajectory=trajectory)
    network = Lpips.from_files(*job.lpips) if job.lpips else None
    side = view_side(job)
    metrics = evaluate(facts.surfels, scene, views, width=side, height=side, lpips=network)
    records = facts.records
    decision = float(np.mean([r.graph_time + r.scoring_time + r.selection_time for r in records])) if records else 0.0
    coverage = frames_coverage(scene, facts.poses)
    return EpisodeRow(method=job.method, scene=job.scene, scene_seed=job.scene_seed, run_seed=job.run_seed,
                      frames=facts.frames, complete=facts.terminal, path_length=facts.path_length,
                      episode_return=float(sum(r.reward for r in records)),
                      psnr=metrics.psnr, ssim=metrics.ssim, lpips=metrics.lpips, depth_mae=metrics.depth_mae,
                      coverage=coverage.final, completeness=metrics.completeness, decision_time=decision,
                      wall_seconds=facts.wall_seconds,
                      path_to_coverage=path_to_share(coverage, trajectory, share=COVERAGE_TARGET),
                      coverage_at_frames=coverage.at(COVERAGE_FRAMES))


def table(rows: list[EpisodeRow]) -> list[dict]:
    """One row per method: the means over its episodes (LPIPS only where computed), and its paired differences
    from the expert in path length and completeness (None for the expert, or without its episodes)."""
    out = []
    for method in dict.fromkeys(r.method for r in rows):
        mine = [r for r in rows if r.method == method]

        def mean(name: str) -> float | None:
            values = [getattr(r, name) for r in mine if getattr(r, name) is not None]
            return float(np.mean(values)) if values else None
        summary = {'method': method, 'episodes': len(mine), 'complete': sum(r.complete for r in mine),
                   'coverage_reached': sum(r.path_to_coverage is not None for r in mine),
                   **{name: mean(name) for name in COLUMNS[1 + len(COUNTS):]}}
        for column, (difference, half) in PAIRED.items():
            found = paired_differences(rows, method=method, column=column)
            summary[difference], summary[half] = (found.mean, found.half) if found else (None, None)
        out.append(summary)
    return out


def cell(name: str, value, row: dict) -> str:
    """A table.md cell: counts as they are, a paired difference with its half-width, the rest rounded."""
    if value is None:
        return '—'
    if name in ('method', *COUNTS):
        return str(value)
    digits = {'psnr': 2, 'frames': 1, 'path_length': 2, 'episode_return': 1, 'path_difference': 2,
              'path_to_coverage': 2, 'coverage_path_difference': 2}.get(name, 3)
    half = {difference: row[h] for difference, h in PAIRED.values()}
    return f'{value:+.{digits}f} ± {half[name]:.{digits}f}' if name in half else f'{value:.{digits}f}'


def write_tables(rows: list[EpisodeRow], folder: Path) -> tuple[Path, Path, Path]:
    """episodes.csv (one row per episode), table.csv and table.md (one row per method, with its paired
    differences from the expert and their 95 % intervals)."""
    folder.mkdir(parents=True, exist_ok=True)
    episodes, summary_csv, markdown = folder / 'episodes.csv', folder / 'table.csv', folder / 'table.md'
    with episodes.open('w', newline='') as handle:
        writer = csv.writer(handle)
        writer.writerow(EpisodeRow._fields)
        writer.writerows(sorted(rows, key=lambda r: (r.method, r.scene_seed, r.run_seed)))
    summary = table(rows)
    with summary_csv.open('w', newline='') as handle:
        writer = csv.DictWriter(handle, fieldnames=[*COLUMNS, *(c for pair in PAIRED.values() for c in pair)])
        writer.writeheader()
        writer.writerows(summary)
    shown = [*COLUMNS, *(difference for difference, _ in PAIRED.values())]
    lines = ['| ' + ' | '.join(HEADINGS[c] for c in shown) + ' |', '|' + '---|' * len(shown)]
    lines += ['| ' + ' | '.join(cell(c, row[c], row) for c in shown) + ' |' for row in summary]
    markdown.write_text('\n'.join(lines) + '\n')
    return episodes, summary_csv, markdown


def row_of_csv(line: dict[str, str]) -> EpisodeRow:
    """An episodes.csv line as the EpisodeRow ``write_tables`` wrote (a column it lacks takes its default)."""
    def value(name: str, text: str):
        if name in ('method', 'scene'):
            return text
        if name == 'complete':
            return text == 'True'
        if text == '':
            return None
        return int(text) if name in ('scene_seed', 'run_seed', 'frames') else float(text)
    return EpisodeRow(**{name: value(name, line[name]) for name in EpisodeRow._fields if name in line})


def read_episodes(path: Path) -> list[EpisodeRow]:
    """The rows of an episodes.csv; ConfigError if the file does not exist."""
    if not path.is_file():
        raise ConfigError(f"The episodes file '{path}' does not exist.")
    with path.open(newline='') as handle:
        return [row_of_csv(line) for line in csv.DictReader(handle)]
