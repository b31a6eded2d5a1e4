"""Frozen configuration dataclasses handed to the library (Hydra lives in ``experiments/``).

Every field is documented; ``validate()`` raises ``ConfigError`` naming the bad value and what
is allowed, before anything is compiled or written.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from typing import Any


class ConfigError(ValueError):
    """A configuration value is out of its allowed range."""


def flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested dict -> {"a.b.c": value}; tuples become lists (JSON-comparable)."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = list(v) if isinstance(v, tuple) else v
    return out


def _check(cond: bool, msg: str) -> None:
    if not cond:
        raise ConfigError(msg)


_TYPES = {  # annotation (postponed, so a string) -> (test, description)
    "int": (lambda v: isinstance(v, int) and not isinstance(v, bool), "an integer"),
    "float": (
        lambda v: isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v),
        "a finite number",
    ),
    "bool": (lambda v: isinstance(v, bool), "true or false"),
    "str": (lambda v: isinstance(v, str), "a string"),
}


def _check_types(obj, prefix: str = "") -> None:
    """Scalar fields must hold their annotated type (``X | None`` also allows None)."""
    for f in dataclasses.fields(obj):
        v, kinds = getattr(obj, f.name), [t.strip() for t in str(f.type).split("|")]
        if v is None and "None" in kinds or kinds[0] not in _TYPES:
            continue
        test, what = _TYPES[kinds[0]]
        _check(test(v), f"{prefix}{f.name} must be {what}, got {v!r} ({type(v).__name__})")


NETWORK_PRECISIONS = ("default", "high", "highest")
# weight of each D_p frame (``lfd.advantage``; new ones are appended: a checkpoint stores the
# index): td (critic 1-step TD, standardised with E's) | td_positive (max(td, 0): a Q-filter) |
# constant (advantage_constant) | decayed (advantage_constant * decay^epoch, bc_aux's) | dapg
# (dapg_lambda0 * dapg_lambda1^epoch, DAPG's) | adaptive (advantage_constant * min(1, mean z^2),
# z: the held-out demo actions' distance to the policy's mean in its std units: the term fades
# as the policy reproduces the demonstrations it never trained on)
ADVANTAGES = ("td", "td_positive", "constant", "decayed", "dapg", "adaptive")
# which sampled demo frames enter D_p: kmeans (within H of E's nearest observation and action
# centroids, the paper's) | none (every sampled frame)
SELECTIONS = ("kmeans", "none")
# form of the D_p term: unclipped (eq. 5); clipped (PPO's clipped surrogate against pi_old's
# likelihood of the demo action); separate (own gradient steps after PPO's, own KL budget)
TERMS = ("unclipped", "clipped", "separate")


def sweepable(default: Any, options: tuple[str, ...] | None = None):
    """A field a sweep may vary per run: traced (no array shape depends on it), so a grid of
    such settings x seeds trains as one vmapped program. A categorical one (a str) names its
    ``options`` and is traced as an index into them (new options are appended: a checkpoint
    stores the index). A config dataclass's fields are the one record of what is sweepable."""
    return dataclasses.field(default=default, metadata={"sweepable": True, "options": options})


def sweepable_fields(cls, group: str) -> dict[str, dataclasses.Field]:
    """{"<group>.<name>": field} of ``cls``'s sweepable fields, in definition order."""
    return {f"{group}.{f.name}": f for f in dataclasses.fields(cls) if f.metadata.get("sweepable")}


# methods' own config classes (subclasses of LfDConfig), filled by guidance.register: how a
# saved or composed config of lfd.method=<name> is rebuilt (config.py imports no method)
LFD_CONFIGS: dict[str, type] = {}


def lfd_config_class(method: str) -> type:
    """The config dataclass of ``lfd.method=method`` (``LfDConfig`` unless it declares one)."""
    return LFD_CONFIGS.get(method, LfDConfig)


@dataclasses.dataclass(frozen=True)
class PPOConfig:
    """PPO hyperparameters. Defaults are the paper's Table 2 (SpinningUp-style PPO).

    Table 2 mapping: policy lr 3e-4 -> ``policy_lr``; value lr 1e-3 -> ``value_lr``; gamma
    0.99 -> ``gamma``; lambda 0.97 -> ``gae_lambda``; clip 0.2 -> ``clip_eps``; target KL 0.01
    -> ``target_kl`` (policy updates stop once approx-KL > 1.5 x target); "update interval 40"
    -> ``update_epochs`` = 40 gradient passes over each collected batch (policy and value).
    """

    num_envs: int = 4  # parallel envs per seed
    unroll_length: int = 1000  # env steps per env per epoch; batch |E| = num_envs * unroll_length
    num_minibatches: int = 1  # minibatches per pass over the batch (1 = full-batch iterations)
    update_epochs: int = 40  # passes over the batch per epoch (Table 2 "update interval")
    policy_lr: float = sweepable(3e-4)  # Adam step size of the policy
    value_lr: float = sweepable(1e-3)  # Adam step size of the value function
    gamma: float = sweepable(0.99)  # discount
    gae_lambda: float = sweepable(0.97)  # GAE lambda
    clip_eps: float = sweepable(0.2)  # PPO ratio clip
    # early-stop policy updates when approx KL > 1.5 * target; 0 = off
    target_kl: float = sweepable(0.01)
    entropy_coef: float = sweepable(0.0)  # entropy bonus weight
    max_grad_norm: float = 0.5  # global-norm gradient clipping (both optimizers); 0 = off
    reward_scaling: float = sweepable(1.0)  # rewards are multiplied by this before GAE
    normalize_observations: bool = True  # running mean/std normaliser inside the networks
    # clip of the normalised observations to [-obs_clip, obs_clip]; None = off (Brax). A feature
    # constant so far has its std clamped at 1e-6, so its first change normalises to ~1e5+
    obs_clip: float | None = None
    normalize_advantages: bool = True  # advantages standardised over the batch
    policy_hidden: tuple[int, ...] = (64, 64)  # policy MLP widths
    value_hidden: tuple[int, ...] = (64, 64)  # value MLP widths
    activation: str = "tanh"  # tanh | relu | swish | elu
    action_transform: str = "clip"  # clip: Gaussian clipped to [-1,1]; tanh: squashed Gaussian
    init_log_std: float = -0.5  # initial state-independent log std
    # matmul precision of the policy/value MLPs only (the physics follows matmul_precision):
    # default = the device's fastest fp32 path (TF32 on recent NVIDIA GPUs) | high | highest
    network_precision: str = "default"

    @property
    def batch_size(self) -> int:
        return self.num_envs * self.unroll_length

    def validate(self) -> None:
        _check_types(self, "ppo.")
        for name in ("num_envs", "unroll_length", "num_minibatches", "update_epochs"):
            v = getattr(self, name)
            _check(isinstance(v, int) and v >= 1, f"ppo.{name} must be an integer >= 1, got {v!r}")
        _check(
            self.batch_size % self.num_minibatches == 0,
            f"ppo.num_envs * ppo.unroll_length = {self.batch_size} must be divisible by "
            f"ppo.num_minibatches = {self.num_minibatches}",
        )
        for name in ("policy_lr", "value_lr"):
            v = getattr(self, name)
            _check(v > 0 and math.isfinite(v), f"ppo.{name} must be > 0, got {v!r}")
        for name in ("gamma", "gae_lambda"):
            v = getattr(self, name)
            _check(0.0 <= v <= 1.0, f"ppo.{name} must be in [0, 1], got {v!r}")
        _check(self.clip_eps > 0, f"ppo.clip_eps must be > 0, got {self.clip_eps!r}")
        _check(
            self.obs_clip is None or self.obs_clip > 0,
            f"ppo.obs_clip must be > 0 or null (off), got {self.obs_clip!r}",
        )
        for name in ("target_kl", "entropy_coef", "max_grad_norm"):
            v = getattr(self, name)
            _check(v >= 0 and math.isfinite(v), f"ppo.{name} must be >= 0, got {v!r}")
        _check(
            self.reward_scaling > 0, f"ppo.reward_scaling must be > 0, got {self.reward_scaling}"
        )
        _check(
            self.activation in ("tanh", "relu", "swish", "elu"),
            f"ppo.activation must be one of tanh, relu, swish, elu; got {self.activation!r}",
        )
        _check(
            self.action_transform in ("clip", "tanh"),
            f"ppo.action_transform must be 'clip' or 'tanh', got {self.action_transform!r}",
        )
        _check(
            self.network_precision in NETWORK_PRECISIONS,
            f"ppo.network_precision must be one of {', '.join(NETWORK_PRECISIONS)}; "
            f"got {self.network_precision!r}",
        )
        for name in ("policy_hidden", "value_hidden"):
            v = getattr(self, name)
            _check(
                len(v) >= 1 and all(isinstance(h, int) and h >= 1 for h in v),
                f"ppo.{name} must be a non-empty list of positive widths, got {v!r}",
            )


@dataclasses.dataclass(frozen=True)
class LfDConfig:
    """Demonstration guidance: the paper's (section III: K-means over E, D_p selection, eq. 5
    term) or a baseline (``method``; demoppo_jax/guidance/).

    Defaults: chosen by the calibration sweeps (experiments/results/calibration/): separate D_p
    steps with a constant advantage, H = the largest of E's own distances, guidance for the whole
    run. The paper's eq. 5 as written (unclipped term in PPO's loss, one-step-TD advantages,
    H = 0.9-quantile, off after 100 epochs) is the `lfd=paper` group.
    """

    # demo frames sampled per epoch as a fraction of |E|; 0 = plain PPO (paper 0.2; calibrated 0.4)
    ratio: float = sweepable(0.0)
    demos: str | None = None  # dataset path; None -> demos/<env>/expert.npz
    # kmeans (the paper's D_p selection) | bc_init (behaviour cloning, then PPO; any ratio > 0
    # turns it on) | dapg (every sampled frame, weight lambda0 lambda1^epoch) | bc_aux (PPO + a
    # decaying BC term: coef * decay^epoch)
    method: str = "kmeans"
    # kmeans (the paper's D_p filter) | none (SELECTIONS)
    selection: str = sweepable("kmeans", SELECTIONS)
    num_clusters: int = 8  # K for the K-means over E's observations
    num_action_clusters: int | None = None  # K for E's actions; None -> num_clusters
    threshold_mode: str = "quantile"  # quantile: H = q-quantile of E's own distances; absolute
    # q in (0, 1] (quantile mode) or H in normalised units (absolute)
    threshold: float = sweepable(1.0)
    kmeans_iters: int = 25  # Lloyd iteration cap
    kmeans_tol: float = 1e-4  # stop when the largest centroid shift is below this
    kmeans_init: str = "kmeans++"  # kmeans++ | random
    kmeans_max_points: int = 8192  # K-means runs on a uniform subsample of E of at most this size
    # guidance off from this epoch on (paper: "after several"); never by default. On 1 M-step
    # paper-preset runs, half the run (125) ended higher on held-out seeds (RESULTS.md, stop study)
    stop_epoch: int = sweepable(1_000_000)
    schedule: str = "constant"  # ratio schedule while on: constant | linear | exponential
    # per-epoch factor: of the exponential schedule; of bc_aux's term weight
    decay: float = sweepable(0.97)
    # D_p frame weight (ADVANTAGES): td | td_positive | constant | ...
    advantage: str = sweepable("constant", ADVANTAGES)
    # advantage given to every D_p frame in 'constant' mode
    advantage_constant: float = sweepable(1.0)
    coef: float = sweepable(1.0)  # weight of the D_p term in the policy loss
    # form of the D_p term (TERMS): unclipped (eq. 5, inside PPO's loss) | clipped (PPO's
    # surrogate vs pi_old) | separate (own steps after PPO's, own Adam state and KL budget)
    term: str = sweepable("separate", TERMS)
    # share of the demo frames (the last ones, whole episodes when recorded in order) never
    # sampled for D_p: lfd/holdout_logprob is the policy's mean log-likelihood on them
    holdout: float = 0.02
    # demo actions clipped to +-this before the policy's inverse transform: a tanh policy's
    # target for a saturated demo action is atanh(limit) (0.995: 3.0; 1.0: atanh(1 - 1e-6) = 7.25)
    action_limit: float = sweepable(1.0)
    # behaviour-cloning pre-training (bc_init always; other methods when bc_pretrain): Adam
    # steps, frames per step, step size (mjrl's BC: 1e-3) of the policy mean's squared error
    bc_pretrain: bool = False
    bc_steps: int = 2000
    bc_batch: int = 256
    bc_lr: float = 1e-3
    # dapg: w = dapg_lambda0 * dapg_lambda1^epoch (hand_dapg's published 0.01, 0.95), times E's
    # largest advantage in the paper's form (dapg_weight=paper) or not, as mjrl's code (code)
    dapg_lambda0: float = sweepable(0.01)
    dapg_lambda1: float = sweepable(0.95)
    dapg_weight: str = "paper"

    def validate(self, batch_size: int | None = None) -> None:
        _check_types(self, "lfd.")
        _check(
            isinstance(self.ratio, (int, float)) and 0.0 <= self.ratio <= 1.0,
            f"lfd.ratio must be in [0, 1], got {self.ratio!r}",
        )
        for name in ("num_clusters", "num_action_clusters"):
            v = getattr(self, name)
            if v is None:
                continue
            _check(isinstance(v, int) and v >= 1, f"lfd.{name} must be an integer >= 1, got {v!r}")
            # K-means sees at most kmeans_max_points points, and at most the batch (the batch
            # is only passed when LfD is on: a tiny batch with LfD off must not fail on this)
            seen = f"lfd.kmeans_max_points {self.kmeans_max_points}"
            if batch_size is not None:
                seen = f"min(batch {batch_size}, {seen})"
            _check(
                v <= min(batch_size or self.kmeans_max_points, self.kmeans_max_points),
                f"lfd.{name} = {v} is larger than the points K-means sees ({seen})",
            )
        _check(
            self.threshold_mode in ("quantile", "absolute"),
            f"lfd.threshold_mode must be 'quantile' or 'absolute', got {self.threshold_mode!r}",
        )
        if self.threshold_mode == "quantile":
            _check(
                0.0 < self.threshold <= 1.0,
                f"lfd.threshold must be in (0, 1] in quantile mode, got {self.threshold!r}",
            )
        else:
            _check(self.threshold > 0, f"lfd.threshold must be > 0, got {self.threshold!r}")
        _check(
            isinstance(self.kmeans_iters, int) and self.kmeans_iters >= 1,
            f"lfd.kmeans_iters must be an integer >= 1, got {self.kmeans_iters!r}",
        )
        _check(self.kmeans_tol >= 0, f"lfd.kmeans_tol must be >= 0, got {self.kmeans_tol!r}")
        _check(
            self.kmeans_init in ("kmeans++", "random"),
            f"lfd.kmeans_init must be 'kmeans++' or 'random', got {self.kmeans_init!r}",
        )
        _check(
            isinstance(self.kmeans_max_points, int) and self.kmeans_max_points >= 1,
            f"lfd.kmeans_max_points must be an integer >= 1, got {self.kmeans_max_points!r}",
        )
        _check(
            isinstance(self.stop_epoch, int) and self.stop_epoch >= 0,
            f"lfd.stop_epoch must be an integer >= 0, got {self.stop_epoch!r}",
        )
        _check(
            self.schedule in ("constant", "linear", "exponential"),
            f"lfd.schedule must be constant, linear or exponential; got {self.schedule!r}",
        )
        _check(0.0 < self.decay <= 1.0, f"lfd.decay must be in (0, 1], got {self.decay!r}")
        _check(
            self.advantage in ADVANTAGES,
            f"lfd.advantage must be one of {', '.join(ADVANTAGES)}; got {self.advantage!r}",
        )
        _check(
            self.selection in SELECTIONS,
            f"lfd.selection must be one of {', '.join(SELECTIONS)}; got {self.selection!r}",
        )
        _check(
            self.advantage != "adaptive" or self.holdout > 0,
            "lfd.advantage=adaptive measures the held-out demo frames: lfd.holdout must be > 0, "
            f"got {self.holdout!r}",
        )
        _check(
            self.term in TERMS,
            f"lfd.term must be one of {', '.join(TERMS)}; got {self.term!r}",
        )
        _check(self.coef >= 0, f"lfd.coef must be >= 0, got {self.coef!r}")
        _check(0.0 <= self.holdout < 1.0, f"lfd.holdout must be in [0, 1), got {self.holdout!r}")
        _check(
            0.0 < self.action_limit <= 1.0,
            f"lfd.action_limit must be in (0, 1], got {self.action_limit!r}",
        )
        # lfd.method is checked against the registry by guidance.validate (config.py imports
        # nothing from guidance/: the registry imports this module)
        for name in ("bc_steps", "bc_batch"):
            v = getattr(self, name)
            _check(v >= 1, f"lfd.{name} must be an integer >= 1, got {v!r}")
        _check(self.bc_lr > 0, f"lfd.bc_lr must be > 0, got {self.bc_lr!r}")
        _check(self.dapg_lambda0 >= 0, f"lfd.dapg_lambda0 must be >= 0, got {self.dapg_lambda0!r}")
        _check(
            0.0 < self.dapg_lambda1 <= 1.0,
            f"lfd.dapg_lambda1 must be in (0, 1], got {self.dapg_lambda1!r}",
        )
        _check(
            self.dapg_weight in ("paper", "code"),
            f"lfd.dapg_weight must be 'paper' or 'code', got {self.dapg_weight!r}",
        )


# the built-in settings a sweep may vary (a method's own config class may add its own)
SWEEPABLE = tuple({**sweepable_fields(LfDConfig, "lfd"), **sweepable_fields(PPOConfig, "ppo")})
CATEGORICAL = {k: f.metadata["options"]
               for k, f in {**sweepable_fields(LfDConfig, "lfd")}.items()
               if f.metadata["options"]}  # fmt: skip


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """One training run (possibly several vmapped seeds / LfD ratios)."""

    env: str = "hopper"  # registered env name (envs.names())
    env_overrides: tuple[tuple[str, Any], ...] = ()  # (key, value) pairs for envs.make
    episode_length: int | None = None  # time limit; None -> the env's default
    # a step with |obs| above this or a non-finite obs/reward ends its episode as diverged
    # (envs.TrainingEnv); None = off, a NaN observation then stops the run
    diverged_obs_limit: float | None = 1e6
    total_steps: int = 200_000  # env steps per seed (rounded up to whole chunks)
    epochs_per_chunk: int = 5  # epochs per compiled lax.scan chunk (host loop granularity)
    seed: int = 0  # base seed; run i uses seed + i
    seeds: int = 1  # independent seeds trained in one vmapped program
    # the seeds themselves when they are not seed, seed + 1, ... (then seeds = its length)
    seed_list: tuple[int, ...] = ()
    lfd_sweep: tuple[float, ...] = ()  # shorthand for sweep (("lfd.ratio", values),)
    # ((key, values), ...) over SWEEPABLE keys: their grid (x seeds) trains as one program
    sweep: tuple[tuple[str, tuple[Any, ...]], ...] = ()
    # named grid points ((name, ((key, value), ...)), ...) over SWEEPABLE keys, each crossed
    # with the sweep's grid; a key a point leaves out keeps this config's value
    variants: tuple[tuple[str, tuple[tuple[str, Any], ...]], ...] = ()
    num_eval_envs: int = 4  # deterministic-policy eval episodes between chunks (0 = off)
    num_devices: int = 1  # data-parallel devices (envs sharded over a 1-D mesh)
    ppo: PPOConfig = dataclasses.field(default_factory=PPOConfig)
    lfd: LfDConfig = dataclasses.field(default_factory=LfDConfig)

    @property
    def swept(self) -> tuple[tuple[str, tuple[Any, ...]], ...]:
        """The sweep with ``lfd_sweep`` folded in as ``lfd.ratio``."""
        extra = (("lfd.ratio", tuple(self.lfd_sweep)),) if self.lfd_sweep else ()
        return extra + tuple((k, tuple(v)) for k, v in self.sweep)

    @property
    def variant_keys(self) -> tuple[str, ...]:
        """The keys any variant sets, in first-seen order."""
        return tuple(dict.fromkeys(k for _, point in self.variants for k, _ in point))

    @property
    def per_run_keys(self) -> tuple[str, ...]:
        """Every key whose value may differ between runs: the variants' and the sweep's."""
        return tuple(dict.fromkeys(self.variant_keys + tuple(k for k, _ in self.swept)))

    @property
    def grid(self) -> tuple[dict[str, Any], ...]:
        """Each grid point's per-run values (variants slowest, then the sweep's keys in order,
        the first slowest); ({},) without sweep or variants."""
        keys = [k for k, _ in self.swept]
        cross = [dict(zip(keys, p)) for p in itertools.product(*(v for _, v in self.swept))]
        if not self.variants:
            return tuple(cross)
        base = {k: self.value_of(k) for k in self.variant_keys}
        return tuple({**base, **dict(point), **c} for _, point in self.variants for c in cross)

    @property
    def variant_names(self) -> tuple[str, ...]:
        """Each grid point's variant name ("" without variants)."""
        n = len(self.grid) // max(1, len(self.variants))
        return tuple(name for name, _ in self.variants for _ in range(n)) or ("",) * n

    def value_of(self, key: str) -> Any:
        """This config's own value of ``key`` ("lfd.coef")."""
        group, name = key.split(".", 1)
        return getattr(getattr(self, group), name)

    @property
    def seed_values(self) -> tuple[int, ...]:
        """The runs' seeds, one per seed index."""
        return tuple(self.seed_list) or tuple(self.seed + i for i in range(self.seeds))

    @property
    def ratios(self) -> tuple[float, ...]:
        """LfD ratio of each grid point (runs are seed-major: seeds x grid points)."""
        return tuple(float(g.get("lfd.ratio", self.lfd.ratio)) for g in self.grid)

    @property
    def num_runs(self) -> int:
        return self.seeds * len(self.grid)

    def run_seed(self, run: int) -> int:
        """Seed of vmapped run ``run`` (seed-major: seeds x grid points)."""
        return self.seed_values[run // len(self.grid)]

    def run_variant(self, run: int) -> str:
        """Variant name of vmapped run ``run`` ("" without variants)."""
        return self.variant_names[run % len(self.grid)]

    def run_values(self, run: int) -> dict[str, Any]:
        """Swept values of vmapped run ``run``."""
        return self.grid[run % len(self.grid)]

    def at(self, values: dict[str, Any]) -> TrainConfig:
        """This config with ``values`` ({"lfd.coef": 0.1, ...}) applied and no sweep."""
        parts: dict[str, dict[str, Any]] = {"ppo": {}, "lfd": {}}
        for k, v in values.items():
            group, name = k.split(".", 1)
            parts[group][name] = v
        return dataclasses.replace(
            self, lfd_sweep=(), sweep=(), variants=(),
            ppo=dataclasses.replace(self.ppo, **parts["ppo"]),
            lfd=dataclasses.replace(self.lfd, **parts["lfd"]),
        )  # fmt: skip

    @property
    def sweepable(self) -> dict[str, dataclasses.Field]:
        """{key: field} of the settings this config's runs may vary (its method's config class
        may add to the built-in ``SWEEPABLE``)."""
        return {**sweepable_fields(type(self.lfd), "lfd"), **sweepable_fields(PPOConfig, "ppo")}

    def values_over_runs(self, key: str) -> set:
        """The values setting ``key`` ("lfd.term") takes over the runs (static)."""
        return {self.at(g).value_of(key) for g in self.grid}

    def options_of(self, key: str) -> tuple[str, ...] | None:
        """The options of a categorical sweepable setting (traced as an index), else None."""
        f = self.sweepable.get(key)
        return None if f is None else f.metadata["options"]

    @property
    def steps_per_epoch(self) -> int:
        return self.ppo.batch_size

    @property
    def num_epochs(self) -> int:
        e = max(1, math.ceil(self.total_steps / self.steps_per_epoch))
        c = self.chunk_epochs
        return math.ceil(e / c) * c

    @property
    def chunk_epochs(self) -> int:
        e = max(1, math.ceil(self.total_steps / self.steps_per_epoch))
        return min(self.epochs_per_chunk, e)

    def validate(self) -> None:
        _check_types(self)
        _check_types(self.ppo, "ppo.")
        _check_types(self.lfd, "lfd.")
        _check(
            isinstance(self.total_steps, int) and self.total_steps >= 1,
            f"total_steps must be an integer >= 1, got {self.total_steps!r}",
        )
        for name in ("epochs_per_chunk", "seeds", "num_devices"):
            v = getattr(self, name)
            _check(isinstance(v, int) and v >= 1, f"{name} must be an integer >= 1, got {v!r}")
        _check(
            isinstance(self.num_eval_envs, int) and self.num_eval_envs >= 0,
            f"num_eval_envs must be an integer >= 0, got {self.num_eval_envs!r}",
        )
        _check(
            self.episode_length is None or self.episode_length >= 1,
            f"episode_length must be >= 1, got {self.episode_length!r}",
        )
        _check(
            self.diverged_obs_limit is None or self.diverged_obs_limit > 0,
            f"env.diverged_obs_limit must be a number > 0 or null (off), got "
            f"{self.diverged_obs_limit!r}",
        )
        self.ppo.validate()
        _check(
            self.ppo.num_envs % self.num_devices == 0,
            f"ppo.num_envs = {self.ppo.num_envs} must be divisible by num_devices = "
            f"{self.num_devices}",
        )
        for r in self.lfd_sweep:
            _check(
                _TYPES["float"][0](r) and 0.0 <= r <= 1.0,
                f"lfd_sweep values must be numbers in [0, 1], got {r!r}",
            )
        self._validate_seeds()
        self._validate_sweep()
        self.lfd.validate(self.ppo.batch_size if max(self.ratios) > 0 else None)

    def _validate_seeds(self) -> None:
        if not self.seed_list:
            return
        bad = [s for s in self.seed_list if not _TYPES["int"][0](s) or s < 0]
        if bad:
            seeds = list(self.seed_list)
            raise ConfigError(f"seeds must be integers >= 0, got {bad[0]!r} in {seeds}")
        _check(
            len(set(self.seed_list)) == len(self.seed_list),
            f"seeds must differ, got {list(self.seed_list)}",
        )
        _check(
            self.seeds == len(self.seed_list),
            f"seeds = {self.seeds} but seed_list has {len(self.seed_list)} seeds",
        )

    def _validate_variants(self) -> None:
        names = [n for n, _ in self.variants]
        _check(len(set(names)) == len(names), f"variant names must differ, got {names}")
        for name, point in self.variants:
            _check(
                isinstance(name, str) and name.replace("_", "").replace("-", "").isalnum(),
                f"variant name {name!r} must be letters, digits, '_' or '-'",
            )
            keys = [k for k, _ in point]
            _check(len(set(keys)) == len(keys), f"variants.{name} sets a key twice: {keys}")
            for k in keys:
                _check(
                    k in self.sweepable,
                    f"variants.{name}.{k} cannot vary per run: only settings no array shape "
                    f"depends on are traced per run ({', '.join(self.sweepable)})",
                )
                _check(
                    k not in dict(self.swept),
                    f"{k} is both swept and set by variants.{name}: pick one",
                )

    def _validate_sweep(self) -> None:
        self._validate_variants()
        keys = [k for k, _ in self.swept]
        for k in keys:
            _check(
                k in self.sweepable,
                f"sweep.{k} cannot be swept: only settings no array shape depends on are traced "
                f"per run ({', '.join(self.sweepable)}); shapes (K, batch sizes, networks), modes "
                "and env settings need separate runs",
            )
        _check(len(set(keys)) == len(keys), f"swept twice (sweep and lfd_sweep?): {keys}")
        for k, values in self.swept:
            _check(len(values) >= 1, f"sweep.{k} needs at least one value, got {list(values)}")
            for v in values:
                try:
                    self.at({k: v}).lfd.validate()
                    self.at({k: v}).ppo.validate()
                except ConfigError as e:
                    raise ConfigError(f"sweep.{k} value {v!r}: {e}") from None
        if self.swept or self.variants:  # every grid point is a valid single run
            for name, g in zip(self.variant_names, self.grid):
                try:
                    self.at(g).validate()
                except ConfigError as e:
                    raise ConfigError(f"variants.{name}: {e}" if name else str(e)) from None

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TrainConfig:
        d = dict(d)
        ppo = dict(d.pop("ppo", {}))
        for k in ("policy_hidden", "value_hidden"):
            if k in ppo:
                ppo[k] = tuple(ppo[k])
        lfd = dict(d.pop("lfd", {}))
        d["env_overrides"] = tuple(tuple(kv) for kv in d.get("env_overrides", ()))
        d["lfd_sweep"] = tuple(d.get("lfd_sweep", ()))
        d["sweep"] = tuple((k, tuple(v)) for k, v in d.get("sweep", ()))
        d["seed_list"] = tuple(d.get("seed_list", ()))
        d["variants"] = tuple(
            (name, tuple(tuple(kv) for kv in point)) for name, point in d.get("variants", ())
        )
        lfd_cls = lfd_config_class(lfd.get("method", LfDConfig.method))
        return cls(ppo=PPOConfig(**ppo), lfd=lfd_cls(**lfd), **d)
