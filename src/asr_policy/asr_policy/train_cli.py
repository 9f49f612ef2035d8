"""asr_train: offline IQL training (with the paper's MMD term) of the learned viewpoint policy on a dataset file.

Writes into the output folder: checkpoint_<step>.pt every --checkpoint-every steps, model.pt (the
latest, what --resume continues), policy.pt (the latest actor alone: the file to ship and run),
losses.csv (every loss term of every step), validation.csv and loss_curves.png.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch

from asr_common.cli import run_command
from asr_common.errors import ConfigError
from asr_policy.learned.dataset import format_stats
from asr_policy.learned.dataset_file import load_dataset
from asr_policy.learned.losses import IqlConfig
from asr_policy.learned.network import NetworkConfig
from asr_policy.learned.training import POLICY_FILE, TrainConfig, train

DEVICES = ('auto', 'cpu', 'cuda')


def _parser() -> argparse.ArgumentParser:
    defaults, iql, network = TrainConfig(), IqlConfig(), NetworkConfig()
    parser = argparse.ArgumentParser(prog='asr_train', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('dataset', type=Path, help='dataset file written by the dataset builder (.npz)')
    parser.add_argument('--output', type=Path, required=True, help='folder for the checkpoints, log and curves')
    parser.add_argument('--steps', type=int, default=defaults.steps, help='IQL updates in all (default: %(default)s)')
    parser.add_argument('--batch', type=int, default=iql.batch, help='transitions per update (default: %(default)s)')
    parser.add_argument('--seed', type=int, default=defaults.seed, help='seed of weights and sampling')
    parser.add_argument('--device', choices=DEVICES, default='auto', help='auto: cuda when available, else cpu')
    parser.add_argument('--threads', type=int, default=defaults.threads,
                        help="torch's CPU threads (default: %(default)s, for cores shared with a simulator)")
    parser.add_argument('--checkpoint-every', type=int, default=defaults.checkpoint_every,
                        help='steps between checkpoints (default: %(default)s)')
    parser.add_argument('--validation', type=float, default=defaults.validation,
                        help='share of the episodes held out for the validation losses (default: %(default)s)')
    parser.add_argument('--width', type=int, default=network.width, help='embedding size d (default: %(default)s)')
    parser.add_argument('--no-injection', action='store_true',
                        help='ablation: no BEV branch, the nodes keep their graph embeddings')
    parser.add_argument('--no-mmd', action='store_true', help='ablation: leave the MMD term out of the actor loss')
    parser.add_argument('--resume', action='store_true',
                        help="continue the output folder's model.pt up to --steps, exactly as if never stopped")
    return parser


def _device(name: str) -> str:
    if name == 'auto':
        return 'cuda' if torch.cuda.is_available() else 'cpu'
    if name == 'cuda' and not torch.cuda.is_available():
        raise ConfigError('--device cuda was asked for, but torch sees no CUDA device.')
    return name


def config_from(args: argparse.Namespace) -> TrainConfig:
    """The training configuration the arguments describe."""
    if args.batch < 1 or args.width < 1:
        raise ConfigError(f'--batch and --width must be positive, not {args.batch} and {args.width}.')
    network = NetworkConfig(width=args.width, bev_injection=not args.no_injection)
    return TrainConfig(steps=args.steps, checkpoint_every=args.checkpoint_every, seed=args.seed,
                       device=_device(args.device), threads=args.threads, validation=args.validation,
                       iql=IqlConfig(batch=args.batch), network=network, mmd=not args.no_mmd)


def run(args: argparse.Namespace) -> None:
    config = config_from(args)
    dataset = load_dataset(args.dataset)
    print(format_stats(dataset.stats))
    print(f'Training {config.steps} steps on {config.device} ({config.threads} thread(s)), batch {config.iql.batch}, '
          f"BEV injection {'on' if config.network.bev_injection else 'off'}, MMD {'on' if config.mmd else 'off'}.")
    start = time.perf_counter()
    result = train(dataset, output=args.output, config=config, resume=args.resume, progress=True)
    elapsed = time.perf_counter() - start
    if result.trained:
        print(f'{result.trained} steps in {elapsed:.0f} s ({1000 * elapsed / result.trained:.0f} ms per step, '
              'checkpoints included).')
    print(f'Model: {result.model} (policy file: {result.model.with_name(POLICY_FILE)})')
    print(f"Checkpoints: {', '.join(p.name for p in result.checkpoints) or 'none new (already trained)'}")
    print(f'Losses: {result.log}')
    print(f'Curves: {result.curves}')


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    return run_command('asr_train', lambda: run(args))


if __name__ == '__main__':
    sys.exit(main())
