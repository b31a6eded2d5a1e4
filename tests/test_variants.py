"""Guidance as parts (selection x weight x form) in named variants of one program, seed lists,
the attribution report and its rliable statistics (probe env, CPU)."""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.training.acme import running_statistics
from hydra import compose, initialize_config_dir

from demoppo_jax import demos as demos_io
from demoppo_jax import guidance
from demoppo_jax.config import ConfigError, LfDConfig, PPOConfig, TrainConfig, sweepable
from demoppo_jax.experiments import attribution, schema, stats
from demoppo_jax.experiments import report as rep
from demoppo_jax.experiments import run as run_cli
from demoppo_jax.experiments.schema import to_train_config
from demoppo_jax.guidance.base import EpochContext, active_rows, knob, max_demo_frames
from demoppo_jax.networks import make_networks
from demoppo_jax.train import make_train

CONF = str((Path(run_cli.__file__).parent / "conf").absolute())
PPO = PPOConfig(num_envs=4, unroll_length=8, update_epochs=3, policy_hidden=(8,), value_hidden=(8,))
BASE = TrainConfig(
    env="probe_reach", total_steps=2 * PPO.batch_size, epochs_per_chunk=2, num_eval_envs=0,
    ppo=PPO, lfd=LfDConfig(ratio=0.5, num_clusters=3, kmeans_iters=5, holdout=0.1),
)  # fmt: skip
VARIANTS = (
    ("ppo", (("lfd.ratio", 0.0),)),
    ("none_decayed", (("lfd.selection", "none"), ("lfd.advantage", "decayed"),
                      ("lfd.decay", 0.5))),
    ("kmeans_dapg", (("lfd.threshold", 0.6), ("lfd.advantage", "dapg"),
                     ("lfd.term", "unclipped"))),
    ("none_adaptive", (("lfd.selection", "none"), ("lfd.advantage", "adaptive"))),
)  # fmt: skip


# ----------------------------------------------------------------------------- config


def test_variants_cross_the_sweep_and_fill_in_the_config_values():
    cfg = dataclasses.replace(BASE, variants=VARIANTS[:2], sweep=(("ppo.gamma", (0.9, 0.99)),),
                              seeds=2, seed_list=(3, 200))  # fmt: skip
    cfg.validate()
    assert cfg.num_runs == 2 * 2 * 2
    assert cfg.variant_names == ("ppo", "ppo", "none_decayed", "none_decayed")
    base = {"lfd.selection": "kmeans", "lfd.advantage": "constant", "lfd.decay": 0.97}
    assert cfg.grid[0] == {"lfd.ratio": 0.0, **base, "ppo.gamma": 0.9}
    assert cfg.grid[3] == {"lfd.ratio": 0.5, "lfd.selection": "none", "lfd.advantage": "decayed",
                           "lfd.decay": 0.5, "ppo.gamma": 0.99}  # fmt: skip
    assert [cfg.run_seed(r) for r in (0, 3, 4, 7)] == [3, 3, 200, 200]
    assert cfg.run_variant(6) == "none_decayed" and cfg.ratios == (0.0, 0.0, 0.5, 0.5)
    back = TrainConfig.from_dict(cfg.to_dict())
    assert back == cfg


@pytest.mark.parametrize(
    "change,match",
    [
        (dict(variants=(("a", (("lfd.num_clusters", 4),)),)), r"variants\.a\.lfd\.num_clusters "
                                                              r"cannot vary per run"),
        (dict(variants=(("a", ()), ("a", ()))), r"variant names must differ"),
        (dict(variants=(("a b", ()),)), r"variant name 'a b' must be letters"),
        (dict(variants=(("a", (("lfd.coef", 0.1),)),), sweep=(("lfd.coef", (0.2,)),)),
         r"lfd\.coef is both swept and set by variants\.a"),
        (dict(variants=(("x", (("lfd.selection", "filter"),)),)),
         r"variants\.x: lfd\.selection must be one of kmeans, none; got 'filter'"),
        (dict(variants=(("x", (("lfd.advantage", "adaptive"), ("lfd.holdout", 0.0))),)),
         r"lfd\.holdout cannot vary per run"),
        (dict(lfd=LfDConfig(ratio=0.5, advantage="adaptive", holdout=0.0)),
         r"lfd\.advantage=adaptive .* lfd\.holdout must be > 0, got 0\.0"),
        (dict(seeds=2, seed_list=(1, 1)), r"seeds must differ, got \[1, 1\]"),
        (dict(seeds=3, seed_list=(1, 2)), r"seeds = 3 but seed_list has 2 seeds"),
        (dict(seeds=1, seed_list=(-1,)), r"seeds must be integers >= 0, got -1"),
    ],
)  # fmt: skip
def test_bad_variants_and_seeds_are_refused(change, match):
    with pytest.raises(ConfigError, match=match):
        dataclasses.replace(BASE, **change).validate()


def test_the_attribution_group_composes_into_named_variants():
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose("config", overrides=["variant=attribution", "seed_list=[0,1,200]"])
    tc = to_train_config(cfg)
    tc.validate()
    names = [n for n, _ in tc.variants]
    assert names[:5] == ["ppo", "ppo_kl03", "ppo_lr1e-3", "kmeans_h1", "none"]
    assert dict(dict(tc.variants)["none"]) == {"lfd.ratio": 0.4, "lfd.selection": "none"}
    assert tc.seed_values == (0, 1, 200) and tc.num_runs == 3 * len(names)
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        bad = compose("config", overrides=["+variants.x.env.name=ant"])
    with pytest.raises(ConfigError, match=r"variants\.x\.env: only lfd and ppo settings"):
        to_train_config(bad)


# ----------------------------------------------------------------------------- the parts


N, OBS, ACT = 16, 3, 2


@pytest.fixture(scope="module")
def tiny(reach_demos_factory):
    net = make_networks(OBS, ACT, PPOConfig(policy_hidden=(8,), value_hidden=(8,)))
    pp, vp = net.init(jax.random.PRNGKey(0))
    rng = np.random.default_rng(0)
    e_obs = jnp.asarray(rng.normal(size=(N, OBS)), jnp.float32)
    norm = running_statistics.update(net.init_normalizer(), e_obs)
    d = reach_demos_factory(n=64, size=OBS)
    return net, pp, vp, norm, e_obs, d.replace(action=d.action[:, :ACT])


def _batch(tiny, cfg, epoch=3, hparams=None):
    net, pp, vp, norm, e_obs, d = tiny
    ctx = EpochContext(
        key=jax.random.PRNGKey(7), epoch=jnp.int32(epoch), ratio=jnp.float32(0.5), e_obs=e_obs,
        e_action=jnp.zeros((N, ACT)), e_advantage=jnp.linspace(-1.5, 2.5, N),
        e_td=jnp.zeros((N,)), policy_params=pp, value_params=vp, normalizer=norm, demos=d,
        gamma=0.99, reward_scaling=1.0, hparams=hparams or {},
    )  # fmt: skip
    return guidance.make(cfg, net, max_demo_frames(0.75, N, 1)).batch(ctx)


def test_each_weight_is_its_formula(tiny):
    net, pp, _, norm, _, d = tiny
    lfd = LfDConfig(ratio=0.5, selection="none", advantage_constant=2.0, decay=0.5, holdout=0.25,
                    dapg_lambda0=0.2, dapg_lambda1=0.5)  # fmt: skip
    aux, m = _batch(tiny, dataclasses.replace(lfd, advantage="decayed"))
    np.testing.assert_allclose(aux.weight, 2.0 * 0.5**3)
    assert float(m["lfd/selected_frac"]) == 1.0 and float(aux.mask.sum()) == 8  # floor(0.5 * 16)
    aux, _ = _batch(tiny, dataclasses.replace(lfd, advantage="dapg"))  # paper: x max_E A = 2.5
    np.testing.assert_allclose(aux.weight, 0.2 * 0.5**3 * 2.5 * 8 / N, rtol=1e-6)
    aux, _ = _batch(tiny, dataclasses.replace(lfd, advantage="adaptive"))
    k = int(0.25 * 64)  # the held-out frames: the last 16
    mean, log_std = net.dist_params(pp, norm, d.obs[-k:])
    z2 = np.mean(((np.asarray(d.action[-k:]) - mean) / np.exp(log_std)) ** 2)
    np.testing.assert_allclose(aux.weight, 2.0 * min(1.0, z2), rtol=1e-5)


def test_selection_none_keeps_the_frames_kmeans_would_judge(tiny):
    """Static none, swept none and swept kmeans draw the same frames; none keeps every active
    one, kmeans the ones within H (here fewer)."""
    cfg = LfDConfig(ratio=0.5, num_clusters=3, threshold_mode="absolute", threshold=1.2)
    k_aux, k_m = _batch(tiny, cfg)
    n_aux, _ = _batch(tiny, dataclasses.replace(cfg, selection="none"))
    for idx, ref in ((1, n_aux), (0, k_aux)):  # traced: an index into SELECTIONS
        aux, _ = _batch(tiny, cfg, hparams={"lfd.selection": jnp.int32(idx)})
        np.testing.assert_array_equal(aux.obs, ref.obs)
        np.testing.assert_array_equal(aux.mask, ref.mask)
    np.testing.assert_array_equal(n_aux.obs, k_aux.obs)
    assert float(n_aux.mask.sum()) == 8 and 0 < float(k_aux.mask.sum()) < 8



def test_a_mixed_dataset_logs_the_kept_share_of_bad_and_expert_frames(tiny):
    """Frames flagged bad (here those with obs[0] > 0) are counted apart: the share of the
    sampled bad / expert frames the K-means filter keeps, by hand from the rows it returns."""
    cfg = LfDConfig(ratio=0.5, num_clusters=3, threshold_mode="absolute", threshold=1.2)
    net, pp, vp, norm, e_obs, d = tiny
    flagged = (tiny[0], pp, vp, norm, e_obs, d.replace(bad=(d.obs[:, 0] > 0).astype(jnp.float32)))
    aux, m = _batch(flagged, cfg)
    plain, m0 = _batch(tiny, cfg)
    np.testing.assert_array_equal(aux.mask, plain.mask)  # the flag changes nothing else
    assert "lfd/selected_frac_bad" not in m0
    bad = np.asarray(aux.obs[:, 0] > 0, np.float32)
    active, mask = (np.arange(aux.mask.shape[0]) < 8).astype(np.float32), np.asarray(aux.mask)
    for key, b in (("bad", bad), ("good", 1 - bad)):
        assert (active * b).sum() > 0
        assert float(m[f"lfd/selected_frac_{key}"]) == pytest.approx(
            (mask * b).sum() / (active * b).sum())
    assert 0 < float(m["lfd/selected_frac_bad"]) + float(m["lfd/selected_frac_good"]) < 2

def test_variant_grid_equals_the_variants_trained_apart(reach_demos):
    """Each named variant of one program == that variant trained alone with static settings."""
    cfg = dataclasses.replace(BASE, variants=VARIANTS)
    t = make_train(cfg, demos=reach_demos)
    state = t.init_runs(t.run_keys(), t.run_ratios())
    _, metrics = jax.device_get(t.chunk(state, t.demos))
    for r, (name, _) in enumerate(VARIANTS):
        solo = make_train(cfg.at(cfg.grid[r]), demos=reach_demos)
        s = solo.init_runs(solo.run_keys(), solo.run_ratios())
        _, m1 = jax.device_get(solo.chunk(s, solo.demos))
        for k, v in m1.items():
            np.testing.assert_allclose(metrics[k][r], v[0], rtol=2e-5, atol=1e-6,
                                       err_msg=f"{name} {k}")  # fmt: skip
    assert np.all(metrics["lfd/separate_updates"][[1, 3]] > 0)  # separate: the default form
    assert np.all(metrics["lfd/separate_updates"][2] == 0)  # unclipped: inside PPO's loss


# ----------------------------------------------------------------------------- statistics


def test_rliable_statistics_by_hand():
    from scipy import stats as sps

    rng = np.random.default_rng(0)
    x = rng.normal(size=(12, 1))
    point, lo, hi = stats.iqm({"x": x}, reps=500)["x"]
    assert point == pytest.approx(sps.trim_mean(x[:, 0], 0.25)) and lo < point < hi
    p = stats.probability_of_improvement(
        {"up": (x + 10, x), "same": (x, x), "down": (x, x + 10)}, reps=500
    )
    assert p["up"] == (1.0, 1.0, 1.0) and p["down"] == (0.0, 0.0, 0.0)
    assert p["same"][0] == pytest.approx(0.5) and p["same"][1] < 0.5 < p["same"][2]


def _save_reach_demos(frames, path: Path, bad_episodes=None) -> None:
    """The probe's demo frames as a dataset file (episodes of 32 frames) for the CLI; with
    ``bad_episodes``, a mixed dataset whose header lists those episodes as bad."""
    n = frames.obs.shape[0]
    mix = {} if bad_episodes is None else {"expert": {"mix": {"bad_episode_ids": bad_episodes}}}
    demos_io.save(demos_io.from_arrays(
        np.asarray(frames.obs), np.asarray(frames.next_obs), np.asarray(frames.action),
        np.asarray(frames.reward), np.zeros(n, bool), np.arange(n) % 32 == 31,
        np.arange(n) // 32, env="probe_reach", **mix,
    ), path)  # fmt: skip


def test_attribution_report_chooses_on_the_tuning_seeds_only(reach_demos, tmp_path):
    """A variant grid trained through the run session, then ``experiments.attribution``: the
    tuned choices come from seeds 0-1, every table row from seeds 200-201. The dataset is
    a mix: the kept share of its bad and expert frames gets columns (selection none: all)."""
    path = tmp_path / "demos.npz"
    _save_reach_demos(reach_demos, path, bad_episodes=[0, 2])
    run_dir = tmp_path / "grid"
    variants = {"ppo": {"lfd": {"ratio": 0.0}}, "ppo_b": {"lfd": {"ratio": 0.0},
                "ppo": {"policy_lr": 1e-2}}, "none": {"lfd": {"selection": "none"}},
                "bcaux_loss_a": {"lfd": {"selection": "none", "advantage": "decayed",
                                         "term": "unclipped", "coef": 0.3}}}  # fmt: skip
    overrides = ["env=probe_reach", "preset=tiny", "logging.progress=false",
                 "logging.tensorboard=false", "compilation_cache_dir=null", "total_steps=128",
                 "epochs_per_chunk=2", "num_eval_envs=2", "seed_list=[0,1,200,201]",
                 "lfd.ratio=0.5",
                 f"lfd.demos={path}", f"logging.run_dir={run_dir}"]  # fmt: skip
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose("config", overrides=overrides)
        cfg.variants = variants
        summary = run_cli.train(cfg, overrides=overrides)
    assert summary["exit_code"] == 0
    text = attribution.analyse(str(run_dir), str(tmp_path / "out"), "0-1", 200, 0, True)
    assert "Reporting seeds 200–201 (2)" in text
    tuning = (tmp_path / "out" / "probe_reach_tuning.csv").read_text().splitlines()
    assert len(tuning) == 1 + 3  # two PPO candidates, one in-loss BC candidate
    for f in ("table.md", "table.csv", "questions.csv", "curves.png", "poi.png"):
        assert (tmp_path / "out" / f"probe_reach_{f}").is_file(), f
    rows = (tmp_path / "out" / "probe_reach_table.csv").read_text().splitlines()[1:]
    assert [r.split(",")[0].split(" (")[0] for r in rows] == ["ppo", "ppo_b", "none",
                                                              "bcaux_loss_a"]  # fmt: skip
    assert all(",2," in r for r in rows)  # two reporting seeds each
    header = (tmp_path / "out" / "probe_reach_table.csv").read_text().splitlines()[0]
    assert header.endswith("selected of bad frames,selected of expert frames")
    by_origin = {r.split(",")[0].split(" (")[0]: r.rsplit(",", 2)[1:] for r in rows}
    assert by_origin["none"] == ["1.00", "1.00"] and by_origin["ppo"] == ["n/a", "n/a"]
    # beside a reference grid (here itself): its variants join as @ref, tuned PPO is its own
    # choice, and a variant against its own runs is a tie: P = 0.5 (its interval resamples)
    attribution.analyse(str(run_dir), str(tmp_path / "out"), "0-1", 200, 0, False,
                        reference=str(run_dir), name="mixed")  # fmt: skip
    q = {r.split(",")[0]: r for r in (tmp_path / "out" / "mixed_questions.csv").read_text()
         .splitlines()[1:]}  # fmt: skip
    tie = q["selection none: these demonstrations over the reference's"]
    assert ",none,none@ref," in tie and tie.count('"0.50 [') == 3
    assert "selection none over tuned PPO" in q and "@ref" in q["selection none over tuned PPO"]


def test_method_names_come_from_the_registry(tmp_path):
    """Tables, curves and the run log name a method by its class's label; an unregistered method
    keeps its own name (no KeyError); a single seed is "1 seed"."""
    from demoppo_jax.experiments.logger import RunLogger

    assert [guidance.label(m) for m in ("kmeans", "dapg", "bc_aux", "bc_init", "mine")] == [
        "DemoPPO", "DAPG", "PPO + BC", "BC init + PPO", "mine"]  # fmt: skip
    log = RunLogger(tmp_path, [0, 0], [0.0, 0.4], 8, tensorboard=False, method="DAPG")
    assert [log.method_of(r) for r in (0, 1)] == ["PPO", "DAPG ratio 0.4"]
    log.rows = [{"epoch": 1, "env_steps": 8, "run": r, "train/episode_return": 1.0 + r}
                for r in (0, 1)]  # fmt: skip
    labels = []
    import demoppo_jax.experiments.logger as logger_mod

    real = logger_mod.plot_curves

    def spy(path, panels, *a, **k):
        labels.extend(c.label for _, lines in panels for c in lines)
        return real(path, panels, *a, **k)

    logger_mod.plot_curves = spy
    try:
        log.plot(tmp_path / "c.png")
    finally:
        logger_mod.plot_curves = real
    assert labels == ["PPO (1 seed)", "DAPG ratio 0.4 (1 seed)"]


def test_config_imports_nothing_from_guidance():
    """One direction only: guidance/ reads the config; the config names no method (the
    registry, guidance.validate, checks lfd.method)."""
    import ast

    import demoppo_jax.config as config_mod

    tree = ast.parse(Path(config_mod.__file__).read_text())
    imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    imported |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert not [m for m in imported if m.startswith("demoppo_jax")], imported


def test_the_library_import_graph_has_no_circle():
    """Module-level imports between demoppo_jax's modules (a package counts as its
    __init__, which importing any of its modules runs) form no cycle; imports inside functions
    or under TYPE_CHECKING do not count."""
    import ast
    import graphlib

    import demoppo_jax

    root = Path(demoppo_jax.__file__).parent
    modules = {".".join(("demoppo_jax", *p.relative_to(root).with_suffix("").parts))
               .removesuffix(".__init__"): p for p in root.rglob("*.py")}  # fmt: skip

    def deps(name: str, path: Path) -> set[str]:
        # a module's own packages are already importing when it runs: no edge to them
        own = {".".join(name.split(".")[:i]) for i in range(1, name.count(".") + 1)}
        out = set()
        for node in ast.parse(path.read_text()).body:  # module level only
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            for n in names:  # importing a.b.c runs the package a.b's __init__ first
                parts = n.split(".")
                out |= {".".join(parts[:i]) for i in range(2, len(parts) + 1)} & modules.keys()
        return out - own

    graph = {m: deps(m, p) - {m} for m, p in modules.items()}
    graphlib.TopologicalSorter(graph).prepare()  # raises CycleError naming the circle


def test_brax_maintenance_warning_is_filtered():
    import warnings

    from demoppo_jax import envs

    with warnings.catch_warnings(record=True) as caught:
        envs.make("hopper")
    assert not [w for w in caught if "not actively being maintained" in str(w.message)]


def test_render_without_a_renderer_fails_before_the_evaluation(monkeypatch, capsys):
    from demoppo_jax import checkpoint as ckpt
    from demoppo_jax.envs import rendering
    from demoppo_jax.experiments import evaluate

    monkeypatch.setattr(rendering, "available", lambda: (False, "no display for GLFW"))

    def no_eval(*a, **k):
        raise AssertionError("evaluated before checking the renderer")

    monkeypatch.setattr(ckpt, "load_policy_params", no_eval)
    policy = Path(run_cli.__file__).parents[1] / "demos/swimmer/expert_ppo/policy"
    with pytest.raises(SystemExit) as exc:
        evaluate.main([f"checkpoint={policy}", "render=true"])
    assert exc.value.code == 2
    assert "cannot render: no display for GLFW" in capsys.readouterr().err


@pytest.mark.parametrize(
    "lfd",
    [["lfd=bc_aux", "lfd.term=separate"], ["lfd.selection=none"],
     ["lfd.selection=none", "lfd.advantage=decayed"]],  # bc_aux in the separate form, as parts
)  # fmt: skip
def test_bc_aux_separate_and_selection_none_from_the_cli(reach_demos, tmp_path, lfd):
    path = tmp_path / "demos.npz"
    _save_reach_demos(reach_demos, path)
    d = tmp_path / "run"
    overrides = ["env=probe_reach", "preset=tiny", "logging.progress=false",
                 "logging.tensorboard=false", "logging.plot=false", "compilation_cache_dir=null",
                 "total_steps=64", "epochs_per_chunk=2", "num_eval_envs=0", "lfd.ratio=0.5",
                 f"lfd.demos={path}", f"logging.run_dir={d}", *lfd]  # fmt: skip
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        summary = run_cli.train(compose("config", overrides=overrides), overrides=overrides)
    assert summary["exit_code"] == 0
    import csv

    rows = list(csv.DictReader((d / "metrics.csv").open()))
    assert all(float(r["lfd/separate_updates"]) > 0 for r in rows)
    assert all(float(r["lfd/selected"]) == float(r["lfd/sampled"]) > 0 for r in rows)  # no filter


def test_progress_shows_the_guided_runs_selection_and_an_eta_from_the_chunk_pace():
    import types

    session = run_cli.RunSession.__new__(run_cli.RunSession)
    session.config = dataclasses.replace(BASE, lfd_sweep=(0.0, 0.4), total_steps=10 * 32)
    shown = {}
    session.bar = types.SimpleNamespace(set_postfix=shown.update, update=lambda n: None)
    nan = float("nan")
    res = types.SimpleNamespace(
        eval_metrics={}, seconds=2.0, epoch_end=2,
        metrics={"train/episode_return": np.array([[1.0, nan], [3.0, nan]]),
                 "lfd/selected_frac": np.array([[0.0, 0.0], [0.9, 0.8]])},
    )  # fmt: skip
    session._show_progress(res)
    assert shown["train_return"] == "-"  # no episode ended in the last epoch
    assert shown["lfd_sel"] == "0.80"  # the guided run's, not the mean with PPO's 0
    # 2 runs x 2 epochs x 32 steps in 2 s = 64 steps/s; 8 epochs x 32 x 2 runs left = 8 s
    assert shown["steps/s"] == "64" and shown["eta"] == "0:08"


def test_in_loss_bc_tuning_allows_what_ppo_itself_stops_at():
    """The in-loss coefficient's KL criterion is 20 % of epochs, or PPO at Table 2's own rate
    where that is higher (ant: 100 %); hand-made runs, AUC = mean training return."""

    def run(seed, ret, kl):
        cols = {"train/episode_return": np.array([ret, ret]), "train/kl_stopped": np.array(kl)}
        return rep.Run("x", 0, seed, 0.0, {}, np.array([1, 2]), np.array([8, 16]), cols)

    def grid(ppo_kl):
        return {"ppo": [run(0, 1.0, ppo_kl)], "ppo_kl": [run(0, 2.0, ppo_kl)],
                "bcaux_loss_a": [run(0, 5.0, [1.0, 1.0])],
                "bcaux_loss_b": [run(0, 3.0, [0.0, 0.5])],
                "bcaux_loss_c": [run(0, 4.0, [1.0, 0.0]), run(9, 99.0, [0.0, 0.0])]}  # fmt: skip

    chosen, rows = attribution.choose(grid([0.0, 0.0]), {0})
    assert chosen == {"ppo_tuned": "ppo_kl"}  # no coefficient stops in <= 20 % of epochs
    assert [r[1] for r in rows if r[0] == "bcaux_loss_tuned" and r[5]] == []
    chosen, _ = attribution.choose(grid([0.0, 1.0]), {0})  # PPO stops in half: b, c allowed
    assert chosen == {"ppo_tuned": "ppo_kl", "bcaux_loss_tuned": "bcaux_loss_c"}  # seed 9 unread
    chosen, _ = attribution.choose(grid([1.0, 1.0]), {0})
    assert chosen["bcaux_loss_tuned"] == "bcaux_loss_a"


@dataclasses.dataclass(frozen=True)
class FirstFramesConfig(LfDConfig):
    """The toy method's settings: its own fields beside LfDConfig's."""

    first_n: int = 4  # the dataset's first frames that count
    scale: float = sweepable(1.0)  # every counted frame's weight (may vary per run)

    def validate(self, batch_size=None):
        super().validate(batch_size)
        if self.first_n < 1:
            raise ConfigError(f"lfd.first_n must be >= 1, got {self.first_n}")


class FirstN(guidance.Selection):
    """The dataset's first ``first_n`` frames, in order (cycled), among the active rows."""

    name = "first_n_test"

    def __call__(self, cfg, networks, ctx, capacity):
        idx = jnp.arange(capacity) % ctx.demos.obs.shape[0]
        frames = jax.tree.map(lambda x: x[idx], ctx.demos)
        active, n = active_rows(ctx.ratio, ctx.e_obs.shape[0], capacity)
        mask = active * (jnp.arange(capacity) < cfg.first_n)
        return guidance.Selected(frames=frames, active=active, n_active=n, mask=mask)


class Scaled(guidance.Weight):
    name = "scaled_test"

    def __call__(self, cfg, networks, ctx, sel):
        s = knob(cfg, ctx.hparams, "lfd.scale")  # traced when swept
        return jnp.full(sel.mask.shape, s, jnp.float32), {"lfd/scale": s}


class TanhLik(guidance.UpdateForm):
    """In PPO's loss: -(1/|rows|) sum w tanh(log pi(a|s))."""

    name = "tanh_test"

    def term(self, aux, logp, clip_eps):
        return -jnp.sum(aux.mask * aux.weight * jnp.tanh(logp)) / jnp.maximum(aux.mask.sum(), 1)


class FirstFrames(guidance.Composition):
    name, label = "first_frames_test", "First frames"
    config_class = FirstFramesConfig
    selection, weight, form = FirstN(), Scaled(), TanhLik()


def test_a_method_defined_here_registers_and_trains_through_the_run_session(reach_demos, tmp_path):
    """A method written in this file from a Selection, a Weight and an UpdateForm of its own,
    with its own config class, is registered and trained by the CLI's session with a sweep over
    one of its own fields (lfd.scale), and named by its label; no library file knows it."""
    with pytest.raises(TypeError, match="a Guidance subclass"):
        guidance.register(object)
    guidance.register(FirstFrames)
    try:
        schema.register()  # the CLI's lfd schema now takes lfd.first_n and lfd.scale
        with pytest.raises(ValueError, match="'first_frames_test' is already registered"):
            guidance.register(type("Other", (FirstFrames,), {}))
        path = tmp_path / "demos.npz"
        _save_reach_demos(reach_demos, path)
        base = [
            "env=probe_reach",
            "preset=tiny",
            "logging.progress=false",
            "logging.tensorboard=false",
            "compilation_cache_dir=null",
            "total_steps=64",
            "epochs_per_chunk=2",
            "num_eval_envs=2",
            "lfd.ratio=0.5",
            f"lfd.demos={path}",
        ]
        own = ["lfd.method=first_frames_test", "lfd.first_n=3", "sweep.lfd.scale=[0.0,5.0]",
               f"logging.run_dir={tmp_path / 'run'}"]  # fmt: skip
        with initialize_config_dir(config_dir=CONF, version_base="1.3"):
            cfg = compose("config", overrides=base + own)
            assert isinstance(to_train_config(cfg).lfd, FirstFramesConfig)
            summary = run_cli.train(cfg, overrides=base + own)
            # its settings are its own: refused for another method, and checked by its class
            with pytest.raises(
                ConfigError,
                match="lfd.first_n is a setting of lfd.method="
                "first_frames_test, not of lfd.method=kmeans",
            ):
                to_train_config(compose("config", overrides=base + ["lfd.first_n=2"]))
            bad = compose("config", overrides=base + ["lfd.method=first_frames_test",
                                                      "lfd.first_n=0"])  # fmt: skip
            with pytest.raises(ConfigError, match="lfd.first_n must be >= 1, got 0"):
                to_train_config(bad).validate()
        assert summary["exit_code"] == 0
        rows = list(csv.DictReader((tmp_path / "run" / "metrics.csv").open()))
        by_scale = {float(r["lfd.scale"]): r for r in rows if r["epoch"] == rows[-1]["epoch"]}
        assert sorted(by_scale) == [0.0, 5.0]
        for scale, r in by_scale.items():  # 3 of floor(0.5 x 32) active rows, weight = scale
            assert float(r["lfd/selected"]) == 3 and float(r["lfd/sampled"]) == 16
            assert float(r["lfd/dp_advantage"]) == scale == float(r["lfd/scale"])
        # its form acts: 0 at weight 0; -5 mean tanh(log pi) > 0 (log pi < 0 at these stds)
        assert float(by_scale[0.0]["lfd/loss"]) == 0.0 and float(by_scale[5.0]["lfd/loss"]) > 0
        assert float(by_scale[5.0]["lfd/dp_logprob"]) < 0
        assert guidance.label("first_frames_test") == "First frames"
    finally:
        guidance.unregister("first_frames_test")
        schema.register()
    with pytest.raises(ConfigError, match="lfd.method must be one of"):
        guidance.validate(dataclasses.replace(BASE, lfd=LfDConfig(method="first_frames_test")))


def test_a_checkpoint_of_the_earlier_state_layout_restores(reach_demos, tmp_path):
    """A state saved when the separate form's Adam state and the BC losses were fields of their
    own (``dp_opt_state``, ``bc_loss``) restores into ``TrainingState.guidance``."""
    import orbax.checkpoint as ocp

    from demoppo_jax import checkpoint as ckpt

    cfg = dataclasses.replace(BASE, lfd=dataclasses.replace(BASE.lfd, bc_pretrain=True,
                                                            bc_steps=2, bc_batch=4))  # fmt: skip
    trainer = make_train(cfg, reach_demos)
    state = jax.jit(trainer.init_runs)(trainer.run_keys(), trainer.run_ratios())
    assert set(state.guidance) == {"separate", "bc_loss"}
    items = {ckpt._legacy(k): v for k, v in ckpt._to_items(state).items()}
    assert any(k.startswith(".dp_opt_state") for k in items) and ".bc_loss" in items
    mngr = ckpt._manager(tmp_path)
    mngr.save(2, args=ocp.args.Composite(state=ocp.args.StandardSave(items),
                                         config=ocp.args.JsonSave(cfg.to_dict()),
                                         progress=ocp.args.JsonSave({"epoch": 2})))  # fmt: skip
    mngr.wait_until_finished()
    mngr.close()
    abstract = jax.eval_shape(trainer.init_runs, trainer.run_keys(), trainer.run_ratios())
    got, progress, step = ckpt.restore(tmp_path, abstract)
    assert step == 2 and progress == {"epoch": 2}
    jax.tree.map(np.testing.assert_array_equal, got, state)


def test_the_settings_options_are_registered_parts():
    """Each built-in option of lfd.selection / lfd.advantage / lfd.term names a registered
    part (a checkpoint stores an index into these options)."""
    from demoppo_jax.config import CATEGORICAL
    from demoppo_jax.guidance import parts

    for key, registry in (("lfd.selection", parts.SELECTIONS), ("lfd.advantage", parts.WEIGHTS),
                          ("lfd.term", parts.FORMS)):  # fmt: skip
        assert set(CATEGORICAL[key]) <= set(registry), key
        assert all(registry[n].name == n for n in CATEGORICAL[key])
