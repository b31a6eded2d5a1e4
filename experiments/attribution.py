"""Which part of the guidance earns the gain: tables and figures of a variant grid.

    python -m experiments.attribution experiments/results/attribution/runs/hopper-attribution \
        --out experiments/results/attribution --tune-seeds 0-4

Reads run directories trained with ``variant=...`` (one program of named variants x seeds,
``experiments/conf/variant/attribution.yaml``). Settings are chosen on the tuning seeds only and
every number of the tables comes from the other seeds:

- PPO tuned: of the variants named ``ppo*``, the best training AUC on the tuning seeds;
- PPO + BC in the loss, tuned: of the variants named ``bcaux_loss*``, the best training AUC
  among those whose KL early stop fires in at most 20 % of epochs on the tuning seeds (or, where
  PPO at Table 2 stops more often than that, no more often than PPO does).

Per variant (reporting seeds): IQM of each run's AUC (mean return over the run) and final return
(mean of its last 10 % of logged points), training and deterministic-evaluation returns, with
95 % stratified-bootstrap intervals; the Table-1 step ratio at 50 % of tuned PPO's maximum; the
probability that a run of the variant beats one of tuned PPO, P(X > Y), with its interval
(``experiments.stats``: rliable). Then the questions ``QUESTIONS`` asks, each as P(X > Y) on the
training AUC, the evaluation AUC and the final evaluation return, beside the share of seeds in
which X beats Y (runs of one seed share their initial networks and env draws: paired).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from demoppo_jax.experiments import report as rep
from demoppo_jax.experiments import stats

KL_STOP_MAX = 0.2  # the in-loss BC coefficient's tuning criterion (share of epochs)
# (question, X, Y): variant names; "ppo_tuned" and "bcaux_loss_tuned" are the tuned choices
QUESTIONS = (
    ("the K-means filter (H = 1.0) over selection none", "kmeans_h1", "none"),
    ("a binding filter (H = 0.9) over selection none", "kmeans_h09", "none"),
    ("a binding filter (H = 0.5) over selection none", "kmeans_h05", "none"),
    ("the advantage filter (td_positive) over the constant weight", "none_tdpos", "none"),
    ("the adaptive weight over the constant weight", "none_adaptive", "none"),
    ("bc_aux's decayed weight over the constant weight (both separate)", "bcaux_sep", "none"),
    ("DAPG's weight over the constant weight (both separate)", "dapg_sep", "none"),
    ("the separate form over the in-loss form (bc_aux, each tuned)", "bcaux_sep",
     "bcaux_loss_tuned"),
    ("guidance (selection none, separate) over tuned PPO", "none", "ppo_tuned"),
    ("calibrated DemoPPO (K-means H = 1.0) over tuned PPO", "kmeans_h1", "ppo_tuned"),
    ("eq. 5 as written (lfd=paper) over tuned PPO", "paper", "ppo_tuned"),
    ("tuned PPO over PPO at Table 2", "ppo_tuned", "ppo"),
)  # fmt: skip
# with --reference (a second grid, e.g. the same variants on expert demonstrations): its variants
# enter as <name>@ref, and the tuned choices come from it
REFERENCE_QUESTIONS = (
    ("a binding filter (H = 0.9) over selection none", "kmeans_h09", "none"),
    ("a binding filter (H = 0.5) over selection none", "kmeans_h05", "none"),
    ("the advantage filter (td_positive) over the constant weight", "none_tdpos", "none"),
    ("selection none over tuned PPO", "none", "ppo_tuned@ref"),
    ("K-means H = 0.9 over tuned PPO", "kmeans_h09", "ppo_tuned@ref"),
    ("K-means H = 0.5 over tuned PPO", "kmeans_h05", "ppo_tuned@ref"),
    ("td_positive over tuned PPO", "none_tdpos", "ppo_tuned@ref"),
    ("selection none: these demonstrations over the reference's", "none", "none@ref"),
    ("K-means H = 0.9: these over the reference's", "kmeans_h09", "kmeans_h09@ref"),
    ("K-means H = 0.5: these over the reference's", "kmeans_h05", "kmeans_h05@ref"),
    ("td_positive: these over the reference's", "none_tdpos", "none_tdpos@ref"),
    # PPO's target KL beside the separate steps (variant=guided_kl, with kmeans_h1 at Table 2's
    # 0.01 on the same demonstrations, against the attribution grid)
    ("calibrated at target KL 0.03 over itself at 0.01", "kmeans_h1_kl03", "kmeans_h1"),
    ("calibrated at target KL 0.1 over itself at 0.01", "kmeans_h1_kl10", "kmeans_h1"),
    ("calibrated at target KL 0.1 over 0.03", "kmeans_h1_kl10", "kmeans_h1_kl03"),
    ("calibrated at 0.01: these demonstrations over the reference's", "kmeans_h1", "kmeans_h1@ref"),
    ("calibrated at target KL 0.01 over tuned PPO", "kmeans_h1", "ppo_tuned@ref"),
    ("calibrated at target KL 0.03 over tuned PPO", "kmeans_h1_kl03", "ppo_tuned@ref"),
    ("calibrated at target KL 0.1 over tuned PPO", "kmeans_h1_kl10", "ppo_tuned@ref"),
)  # fmt: skip
SCORES = {  # score name -> (metric, kind)
    "train AUC": ("train", "auc"),
    "train final": ("train", "final"),
    "eval AUC": ("eval", "auc"),
    "eval final": ("eval", "final"),
}


def parse_seeds(text: str) -> set[int]:
    """ "0-4" or "0,1,2" -> {0, 1, 2, ...}."""
    out = set()
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.update(range(int(lo), int(hi or lo) + 1))
    return out


def run_score(run: rep.Run, metric: str, kind: str) -> float:
    """A run's AUC (mean of its logged returns, per epoch or per evaluation) or final return
    (mean of the last 10 % of them, at least one)."""
    v = run.columns[rep.metric_column(metric)]
    v = rep._ffill(v)
    v = v[np.isfinite(v)]
    if not v.size:
        return math.nan
    return float(v.mean() if kind == "auc" else v[-max(1, math.ceil(0.1 * len(v))) :].mean())


def by_variant(runs: list[rep.Run]) -> dict[str, list[rep.Run]]:
    out: dict[str, list[rep.Run]] = {}
    for r in runs:
        if "variant" not in r.config:
            raise rep.ReportError(f"{r.source}: no variant column (not a variant grid)")
        out.setdefault(str(r.config["variant"]), []).append(r)
    return out


def choose(variants: dict[str, list[rep.Run]], tune: set[int]) -> tuple[dict, list[list]]:
    """The tuned choices on the tuning seeds: ({alias: variant}, rows of the tuning table)."""
    rows, chosen = [], {}

    def kl_rate(runs: list[rep.Run]) -> float:
        return float(np.mean([np.nanmean(r.columns["train/kl_stopped"]) for r in runs]))

    # where PPO at Table 2 stops more often than KL_STOP_MAX (ant), no more often than it does
    ppo = [r for r in variants.get("ppo", []) if r.seed in tune]
    bc_kl_max = max(KL_STOP_MAX, kl_rate(ppo)) if ppo else KL_STOP_MAX
    for alias, prefix, kl_max in (("ppo_tuned", "ppo", None),
                                  ("bcaux_loss_tuned", "bcaux_loss", bc_kl_max)):  # fmt: skip
        cands = []
        for name, runs in variants.items():
            if not (name == prefix or name.startswith(prefix + "_")):
                continue
            t = [r for r in runs if r.seed in tune]
            if not t:
                raise rep.ReportError(f"{name}: no run on the tuning seeds {sorted(tune)}")
            auc = float(np.mean([run_score(r, "train", "auc") for r in t]))
            kl = kl_rate(t)
            ok = kl_max is None or kl <= kl_max
            cands.append((auc if ok else -math.inf, name))
            rows.append([alias, name, len(t), round(auc, 1), round(kl, 3), ok])
        if cands:
            best = max(cands)
            if math.isfinite(best[0]):
                chosen[alias] = best[1]
    for row in rows:
        row.append(chosen.get(row[0]) == row[1])
    return chosen, rows


def _parts(run: rep.Run) -> str:
    c = run.config
    if run.ratio == 0:
        return "—"
    sel = c.get("lfd.selection", "kmeans")
    sel = f"K-means H={c.get('lfd.threshold')}" if sel == "kmeans" else "none"
    form = {"separate": "separate", "unclipped": "in loss", "clipped": "in loss, clipped"}
    return f"{sel} · {c.get('lfd.advantage')} · {form.get(c.get('lfd.term'), c.get('lfd.term'))}"


def _mean_of(runs: list[rep.Run], col: str) -> float:
    """Mean over ``runs`` of each run's mean of ``col`` over the epochs that logged it (NaN
    where no run did)."""
    vals = [np.nanmean(c) for r in runs
            if col in r.columns and np.isfinite(c := r.columns[col]).any()]  # fmt: skip
    return float(np.mean(vals)) if vals else np.nan


def _fmt(t: tuple[float, float, float], nd: int = 0) -> str:
    return f"{t[0]:.{nd}f} [{t[1]:.{nd}f}, {t[2]:.{nd}f}]"


def analyse(path: str, out: str, tune_text: str, reps: int, seed: int, plots: bool,
            reference: str | None = None, name: str | None = None) -> str:  # fmt: skip
    runs = [r for d in rep.find_run_dirs([path]) for r in rep.load_runs(d)]
    env = runs[0].config["env.name"]
    variants = by_variant(runs)
    tune = parse_seeds(tune_text)
    questions = QUESTIONS
    if reference is None:
        chosen, tuning_rows = choose(variants, tune)
        for alias, v in chosen.items():
            variants[alias] = variants[v]
    else:
        ref_runs = [r for d in rep.find_run_dirs([reference]) for r in rep.load_runs(d)]
        if ref_runs[0].config["env.name"] != env:
            raise rep.ReportError(f"{reference} is {ref_runs[0].config['env.name']}, not {env}")
        ref = by_variant(ref_runs)
        ref_chosen, tuning_rows = choose(ref, tune)
        # the reference's variants less its tuning candidates that were not chosen
        keep = {k for k in ref if not k.startswith(("ppo", "bcaux_loss"))} | set(
            ref_chosen.values()
        )
        variants.update({f"{k}@ref": ref[k] for k in ref if k in keep})
        chosen = {f"{a}@ref": f"{v}@ref" for a, v in ref_chosen.items()}
        for alias, v in chosen.items():
            variants[alias] = variants[v]
        questions = REFERENCE_QUESTIONS
    stem = name or env
    # every run over the steps all of them reached (a grid still training is compared so far)
    common = min(int(r.steps[-1]) for v in variants.values() for r in v)
    test = {k: [rep._truncate(r, common) for r in v if r.seed not in tune]
            for k, v in variants.items()}  # fmt: skip
    seeds = sorted({r.seed for v in test.values() for r in v})
    if not seeds:
        raise rep.ReportError(f"no run outside the tuning seeds {sorted(tune)}")
    score = {s: {k: np.array([[run_score(r, *m)] for r in v]) for k, v in test.items()}
             for s, m in SCORES.items()}  # fmt: skip
    iqms = {s: stats.iqm(score[s], reps, seed) for s in SCORES}
    base = chosen.get("ppo_tuned@ref" if reference else "ppo_tuned", "ppo")
    base = base if base in test else next(iter(test))
    poi = stats.probability_of_improvement(
        {k: (score["train AUC"][k], score["train AUC"][base]) for k in test}, reps, seed
    )
    # Table-1 step ratios at 50 % of tuned PPO's maximum, with the report's bootstrap
    order = [base] + [k for k in test if k != base and k not in chosen]
    methods = [rep.Method(env, (k,), k, test[k]) for k in order]
    curves = rep.build_curves(env, methods, "train", 5)
    ratio50 = {c.demo.label: (c.steps[rep.LEVELS.index(50), 2], *c.ci[rep.LEVELS.index(50)])
               for c in rep.compare(curves, min(reps, 2000), seed)}  # fmt: skip
    outp = Path(out)
    outp.mkdir(parents=True, exist_ok=True)
    base_alias, bc_alias = (
        f"{a}@ref" if reference else a for a in ("ppo_tuned", "bcaux_loss_tuned")
    )
    header = ["variant", "parts", "seeds", "train AUC (IQM)", "train final (IQM)",
              "eval AUC (IQM)", "eval final (IQM)", f"steps to 50 % / {base}'s",
              f"P(> {base}) on train AUC", "selected fraction", "KL-stop rate"]  # fmt: skip
    # on a mixed dataset: the share of the sampled bad / expert frames kept, by origin
    origins = {c: label for c, label in (("lfd/selected_frac_bad", "bad"),
                                         ("lfd/selected_frac_good", "expert"))
               if any(c in r.columns for v in test.values() for r in v)}  # fmt: skip
    header += [f"selected of {label} frames" for label in origins.values()]
    rows, md = [], []
    for k in [v for v in test if v not in chosen]:
        r0 = test[k][0]
        sel = _mean_of(test[k], "lfd/selected_frac")
        kl = np.nanmean([np.nanmean(r.columns["train/kl_stopped"]) for r in test[k]])
        r50 = ratio50.get(k)
        tag = " (PPO tuned)" if k == chosen.get(base_alias) else (
            " (in-loss BC tuned)" if k == chosen.get(bc_alias) else "")  # fmt: skip
        cells = [k + tag, _parts(r0), len(test[k])] + [_fmt(iqms[s][k]) for s in SCORES] + [
            "1 (baseline)" if k == base else
            (f"{r50[0]:.2f} [{r50[1]:.2f}, {r50[2]:.2f}]" if r50 else "n/a"),
            "—" if k == base else _fmt(poi[k], 2),
            "n/a" if r0.ratio == 0 else f"{sel:.2f}", f"{kl:.2f}",
        ] + [("n/a" if np.isnan(x := _mean_of(test[k], c)) else f"{x:.2f}") for c in origins]
        rows.append(cells)
        md.append("| " + " | ".join(str(c) for c in cells) + " |")
    rep._csv(outp / f"{stem}_table.csv", header, rows)
    # the questions: P(X > Y) per score, and the paired share of seeds where X beats Y
    compared = ("train AUC", "eval AUC", "eval final")
    qhead = ["question", "X", "Y", *(f"P(X > Y), {s}" for s in compared),
             "seeds X > Y (train AUC)"]  # fmt: skip
    qrows, qmd = [], []
    for text, x, y in questions:
        if x not in test or y not in test:
            continue
        cells = [text, chosen.get(x, x), chosen.get(y, y)]
        for s in compared:
            p = stats.probability_of_improvement({"q": (score[s][x], score[s][y])}, reps, seed)["q"]
            cells.append(_fmt(p, 2))
        sx = {r.seed: run_score(r, "train", "auc") for r in test[x]}
        sy = {r.seed: run_score(r, "train", "auc") for r in test[y]}
        paired = sorted(set(sx) & set(sy))
        cells.append(f"{sum(sx[s] > sy[s] for s in paired)} of {len(paired)}")
        qrows.append(cells)
        qmd.append("| " + " | ".join(str(c) for c in cells) + " |")
    rep._csv(outp / f"{stem}_questions.csv", qhead, qrows)
    rep._csv(outp / f"{stem}_tuning.csv",
             ["choice", "candidate", "tuning seeds", "train AUC (mean)", "KL-stop rate",
              "meets the KL criterion", "chosen"], tuning_rows)  # fmt: skip
    lines = [
        f"# {stem}: which part earns the gain",
        "",
        f"Reporting seeds {seeds[0]}–{seeds[-1]} ({len(seeds)}); settings chosen on seeds "
        f"{tune_text} only (`{stem}_tuning.csv`): PPO tuned = `{chosen.get(base_alias)}`, "
        f"in-loss BC tuned = `{chosen.get(bc_alias)}`"
        + (f"; `@ref`: {reference}" if reference else "")
        + ". IQM over seeds with 95 % "
        "stratified-bootstrap intervals; P(X > Y): the probability that a run of X beats one "
        f"of Y (rliable). AUC: the mean return over the run's first {common:,} env steps (every "
        "run's); final: its last 10 % of them.",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
        *md,
        "",
        "| " + " | ".join(qhead) + " |",
        "|" + "---|" * len(qhead),
        *qmd,
        "",
    ]
    (outp / f"{stem}_table.md").write_text("\n".join(lines))
    if plots:
        _plot(outp, stem, test, chosen, base, poi)
    return "\n".join(lines)


CURVES = ("ppo", "ppo_tuned", "kmeans_h1", "none", "kmeans_h09", "kmeans_h05", "none_tdpos",
          "bcaux_sep", "bcaux_loss_tuned", "paper", "kmeans_h1_kl03", "kmeans_h1_kl10",
          "ppo_tuned@ref", "none@ref", "kmeans_h09@ref", "kmeans_h05@ref",
          "none_tdpos@ref")  # fmt: skip


def _plot(out: Path, env: str, test: dict, chosen: dict, base: str, poi: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    for ax, metric in zip(axes, ("train", "eval")):
        col = rep.metric_column(metric)
        kl = any(k.startswith("kmeans_h1_kl") for k in test)  # then also Table 2's KL
        for k in CURVES + ("kmeans_h1@ref",) * kl:
            if k not in test:
                continue
            runs = test[k]
            v = np.stack([rep._ffill(r.columns[col]) for r in runs])
            keep = np.isfinite(v).all(axis=0)
            steps = runs[0].steps[keep]
            v = rep.smooth(v[:, keep], 5 if metric == "train" else 1)
            name = f"{k} = {chosen[k]}" if k in chosen else k
            ax.plot(steps, v.mean(0), label=name, lw=1.4)
        ax.set_xlabel("env steps per run")
        ax.set_ylabel(f"{metric} return (mean over seeds)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / f"{env}_curves.png", dpi=110)
    plt.close(fig)
    names = [k for k in poi if k != base and k not in chosen]
    fig, ax = plt.subplots(figsize=(6.5, 0.32 * len(names) + 1.2))
    for i, k in enumerate(names):
        p, lo, hi = poi[k]
        ax.errorbar([p], [i], xerr=[[p - lo], [hi - p]], fmt="o", color="C0", capsize=3)
    ax.axvline(0.5, color="gray", ls="--", lw=1)
    ax.set_yticks(range(len(names)), names, fontsize=8)
    ax.set_xlim(0, 1)
    ax.set_xlabel(f"P(variant > {base}) on the training AUC, 95 % interval")
    fig.tight_layout()
    fig.savefig(out / f"{env}_poi.png", dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m experiments.attribution",
                                description=__doc__.split("\n")[0])  # fmt: skip
    p.add_argument("path", help="a variant grid's run directory")
    p.add_argument("--out", required=True, help="folder for the tables and figures")
    p.add_argument("--tune-seeds", default="0-4", help="seeds the choices are made on (0-4)")
    p.add_argument("--resamples", type=int, default=5000, help="bootstrap resamples")
    p.add_argument("--seed", type=int, default=0, help="bootstrap random seed")
    p.add_argument("--reference", default=None,
                   help="a second grid (e.g. the same variants on expert demonstrations): its "
                   "variants enter as <name>@ref and the tuned choices come from it")  # fmt: skip
    p.add_argument("--name", default=None, help="file-name stem of the outputs (default: the env)")
    p.add_argument("--no-plots", action="store_true")
    a = p.parse_args(argv)
    try:
        print(analyse(a.path, a.out, a.tune_seeds, a.resamples, a.seed, not a.no_plots,
                      a.reference, a.name))  # fmt: skip
    except (rep.ReportError, stats.StatsUnavailable) as e:
        print(f"error: {e}", file=sys.stderr)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
