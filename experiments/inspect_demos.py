"""Inspect a demonstration dataset file.

    python -m experiments.inspect_demos demos/ant/expert.npz [--env ant] [--plot returns.png]

Loads (and so fully validates, checksum included) the file, prints a readable summary and
optionally saves a histogram of the episode returns. A bad file gives a one-line
``error: ...`` on stderr and exit status 2, like every command's bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path


def _fmt_vec(xs: Sequence[float], limit: int = 8) -> str:
    body = ", ".join(f"{x:+.3f}" for x in xs[:limit])
    return f"[{body}{', ...' if len(xs) > limit else ''}]"


def format_summary(path: Path, s: dict) -> str:
    expert = f"algo={s['expert_algo']}"
    if s["expert_train_steps"] is not None:
        expert += f", train_steps={s['expert_train_steps']:,}"
    if s["expert_checkpoint"]:
        expert += f", checkpoint={s['expert_checkpoint']}"
    lines = [
        f"file:          {path}",
        f"env:           {s['env']}",
        f"obs_size:      {s['obs_size']}",
        f"action_size:   {s['action_size']}",
        f"frames:        {s['num_frames']}",
        f"episodes:      {s['num_episodes']}  (length mean {s['episode_length_mean']:.1f}, "
        f"min {s['episode_length_min']}, max {s['episode_length_max']}; "
        f"{s['num_terminated']} terminated, {s['num_truncated']} truncated)",
        f"return:        mean {s['return_mean']:.4g} +- {s['return_std']:.4g}  "
        f"(min {s['return_min']:.4g}, max {s['return_max']:.4g})",
        f"action min:    {_fmt_vec(s['action_min'])}",
        f"action max:    {_fmt_vec(s['action_max'])}",
        f"expert:        {expert}",
        f"seed:          {s['seed']}",
        f"created:       {s['created_at']} (demoppo-jax {s['package_version']}, "
        f"format v{s['format_version']})",
        f"checksum:      sha256 {s['sha256'][:16]}... OK",
    ]
    return "\n".join(lines)


def save_return_histogram(returns: Sequence[float], out: Path, title: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.hist(list(returns), bins=min(30, max(5, len(returns) // 2)), color="tab:blue")
    ax.set_xlabel("episode return")
    ax.set_ylabel("episodes")
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m experiments.inspect_demos",
        description="Validate a demonstration dataset (.npz) and print a summary.",
    )
    p.add_argument("file", type=Path, help="dataset file, e.g. demos/<env>/expert.npz")
    p.add_argument("--env", default=None, help="fail unless the dataset is for this env")
    p.add_argument("--plot", type=Path, default=None, help="save a return histogram PNG here")
    p.add_argument("--json", action="store_true", help="print the summary as JSON instead")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from demoppo_jax import demos

    try:
        ds = demos.load(args.file, env=args.env)
    except demos.DemoDatasetError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    s = demos.summary(ds)
    if args.json:
        print(json.dumps(s, indent=2))
    else:
        print(format_summary(args.file, s))
    if args.plot is not None:
        try:
            out = save_return_histogram(
                ds.meta["episode_returns"],
                args.plot,
                f"{s['env']}: {s['num_episodes']} episodes ({s['expert_algo']})",
            )
        except (OSError, ValueError) as e:
            print(f"error: cannot save plot {args.plot}: {e}", file=sys.stderr)
            return 2
        print(f"saved return histogram to {out}", file=sys.stderr if args.json else sys.stdout)
    return 0


if __name__ == "__main__":
    sys.exit(main())
