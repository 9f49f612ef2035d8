"""Short closed-loop episodes over DDS in a row, as a newcomer's first runs:
does every frame the bridge sent reach the map?

Each episode is `asr_launch asr_bringup explore.launch.yaml` at the main job's 512x512 frames
with a small budget (8 frames, one Adam step, 16x16 scoring by default). From each bag
it counts the frames the bridge sent and the mapping node's last map_updated, checks
that the first frame was integrated and that the saved map holds Gaussians, and
prints the wall time. A frame whose parts raced each other at start-up would show here
as a lost first frame and a long wait.

    source scripts/env.sh && python bench/episodes_in_a_row.py --runs 5
    python bench/episodes_in_a_row.py --runs 3 --param mapping:threads:=2
"""

from __future__ import annotations

import argparse
import os
import subprocess
import tempfile
import time
from pathlib import Path

from rosbags.highlevel import AnyReader

SHORT = ['sim_bridge:scene:=two_room', 'sim_bridge:frame_budget:=8', 'mapping:iterations:=1',
         'mapping:scoring_width:=16', 'mapping:scoring_height:=16']


def vertices(ply: Path) -> int:
    """The vertex count a PLY header declares (0 when there is no file)."""
    if not ply.exists():
        return 0
    header = ply.read_bytes().split(b'end_header', 1)[0].decode('ascii', errors='replace')
    return next((int(line.split()[-1]) for line in header.splitlines() if line.startswith('element vertex')), 0)


def episode(folder: Path, overrides: list[str], timeout: float) -> dict:
    bag, map_dir = folder / 'bag', folder / 'map'
    words = [w for o in [*SHORT, f'episode_recorder:output:={bag}', f'policy:map_directory:={map_dir}', *overrides]
             for w in (('--param', o) if ':' in o.partition(':=')[0] else (o,))]  # NODE:NAME:= or a launch argument
    started = time.perf_counter()
    try:
        run = subprocess.run(['asr_launch', 'asr_bringup', 'explore.launch.yaml', *words], capture_output=True,
                             text=True, timeout=timeout, check=False)
        code, output = run.returncode, run.stdout + run.stderr
    except subprocess.TimeoutExpired as exc:
        code, output = 'timeout', (exc.stdout or b'').decode(errors='replace')
    wall = time.perf_counter() - started
    sent, updates = 0, []
    if (bag / 'metadata.yaml').exists():
        with AnyReader([bag]) as reader:
            for connection, _, raw in reader.messages():
                if connection.topic == '/rgb/image_raw':
                    sent += 1
                elif connection.topic == '/map_updated':
                    updates.append(reader.deserialize(raw, connection.msgtype))
    last = updates[-1] if updates else None
    integrated = last.frames_integrated if last else 0
    first_integrated = any(u.frames_integrated >= 1 and u.frames_dropped == 0 for u in updates)
    return {'code': code, 'wall': wall, 'sent': sent, 'integrated': integrated,
            'dropped': last.frames_dropped if last else 0, 'first': first_integrated,
            'gaussians': vertices(map_dir / 'map.ply'), 'errors': [line for line in output.splitlines()
                                                                 if 'ERROR' in line or 'died' in line][:3]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=5, help='episodes in a row')
    parser.add_argument('--param', action='append', default=[], metavar='NODE:NAME:=VALUE', help='extra overrides')
    parser.add_argument('--timeout', type=float, default=600.0, help='seconds per episode')
    args = parser.parse_args()
    print(f'{len(os.sched_getaffinity(0))} cores; {args.runs} episodes of {" ".join(SHORT + args.param)}')
    good = 0
    with tempfile.TemporaryDirectory() as tmp:
        for run in range(args.runs):
            result = episode(Path(tmp) / f'run{run}', args.param, args.timeout)
            ok = (result['code'] == 0 and result['sent'] > 0 and result['integrated'] == result['sent']
                  and result['first'] and result['gaussians'] > 0)
            good += ok
            print(f"run {run + 1}: {'ok  ' if ok else 'FAIL'} exit {result['code']}, {result['wall']:.1f} s, "
                  f"frames sent {result['sent']}, integrated {result['integrated']}, dropped {result['dropped']}, "
                  f"first frame integrated {result['first']}, map {result['gaussians']} Gaussians")
            for line in result['errors']:
                print(f'    {line[:200]}')
    print(f'{good} of {args.runs} episodes integrated every frame and saved a non-empty map')


if __name__ == '__main__':
    main()
