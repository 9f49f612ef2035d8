"""Episodes per minute of asr_evaluate and asr_collect with 1 and 2 workers, side by side in one run.

Each configuration runs the same episodes (two_room validation scenes, a 30-frame budget, the
reduced setting: 64x64 frames, one Adam step, 16x16 scoring). "2 workers x 2 threads"
is what every library does by default (a pool as large as the machine in each
process); the commands now give each worker its share of the cores (1 thread each on
2 cores). One worker is measured with one thread and with every core, since one
episode already runs faster on two threads.

    source scripts/env.sh && python bench/workers_throughput.py
    python bench/workers_throughput.py --episodes 6 --tools collect
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
import time
from pathlib import Path

from asr_common.threads import available_cores

REDUCED = ['--profile', 'reduced']


def command(tool: str, episodes: int, output: Path, jobs: int, threads: int) -> list[str]:
    params = list(REDUCED)
    common = ['--jobs', str(jobs), '--threads', str(threads), '--budget', '30', *params]
    if tool == 'evaluate':  # methods x scenes x seeds = episodes
        return ['asr_evaluate', '--methods', 'activegs', '--scene', 'two_room', '--family', 'validation',
                '--scenes', str(episodes), '--seeds', '1', '--views', '5', '--output', str(output), *common]
    return ['asr_collect', '--episodes', str(episodes), '--scene', 'two_room', '--output', str(output), *common]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--episodes', type=int, default=6, help='episodes per configuration')
    parser.add_argument('--tools', nargs='+', default=['evaluate', 'collect'], choices=['evaluate', 'collect'])
    args = parser.parse_args()
    cores = available_cores()
    configs = [(1, 1), (1, cores), (2, max(1, cores // 2)), (2, cores)]
    print(f'{cores} cores; {args.episodes} episodes per configuration (two_room, 30 frames, reduced setting)')
    with tempfile.TemporaryDirectory() as tmp:
        for tool in args.tools:
            rates = {}
            for jobs, threads in configs:
                output = Path(tmp) / f'{tool}_{jobs}_{threads}'
                started = time.perf_counter()
                run = subprocess.run(command(tool, args.episodes, output, jobs, threads), capture_output=True,
                                     text=True, check=False)
                seconds = time.perf_counter() - started
                if run.returncode != 0:
                    raise SystemExit(f'asr_{tool} failed: {run.stderr[-2000:]}')
                rates[jobs, threads] = args.episodes / seconds * 60
                print(f'asr_{tool:8s} {jobs} worker(s) x {threads} thread(s): {seconds:6.1f} s, '
                      f'{rates[jobs, threads]:5.2f} episodes/min')
            shared = rates[configs[2]]
            print(f'asr_{tool}: 2 workers x {configs[2][1]} thread(s) give {shared / rates[configs[0]]:.2f}x the '
                  f'throughput of 1 worker x 1 thread and {shared / rates[configs[1]]:.2f}x that of 1 worker x {cores} '
                  f'threads (aim 1.8x); 2 workers x {cores} threads give {rates[configs[3]] / rates[configs[1]]:.2f}x')


if __name__ == '__main__':
    main()
