"""End-to-end CLI: outputs, resume equality, run-dir protection, bad inputs (probe env, CPU)."""

from __future__ import annotations

import csv
import hashlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import jax
import pytest
from hydra import compose, initialize_config_dir

from demoppo_jax.experiments import run as run_cli
from demoppo_jax.experiments.common import UserError

CONF = str((Path(run_cli.__file__).parent / "conf").absolute())
BASE = ["env=probe_reach", "preset=tiny", "logging.progress=false", "logging.tensorboard=false",
        "compilation_cache_dir=null",
        "epochs_per_chunk=2", "num_eval_envs=2"]  # fmt: skip


def _train(overrides):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose("config", overrides=overrides)
        return run_cli.train(cfg, overrides=overrides)


def _rows(run_dir: Path):
    with (run_dir / "metrics.csv").open() as f:
        return list(csv.DictReader(f))


def _snapshot(root: Path) -> dict[str, str]:
    out = {}
    for p in sorted(root.rglob("*")):
        if p.is_file():
            out[str(p.relative_to(root))] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("runs") / "full"
    summary = _train(BASE + ["total_steps=256", f"logging.run_dir={d}"])  # 8 epochs, 4 chunks
    return d, summary


def test_run_writes_outputs(full_run):
    d, summary = full_run
    assert summary["exit_code"] == 0 and summary["epochs"] == 8
    for f in (
        "config.yaml",
        "metrics.csv",
        "learning_curve.png",
        "summary.json",
        "train_config.json",
    ):
        assert (d / f).is_file(), f
    assert (d / "checkpoints").is_dir() and len(list((d / "checkpoints").iterdir())) == 3  # keep 3
    rows = _rows(d)
    assert [int(r["epoch"]) for r in rows] == list(range(1, 9))
    assert rows[-1]["eval/episode_reward"] != ""
    # the env's own metrics: probe_reach's reward_reach is its reward, so its per-step mean is
    # train/reward_mean (no step diverges on the probe)
    for r in rows:
        assert float(r["env/reward_reach"]) == pytest.approx(float(r["train/reward_mean"]), 1e-5)


def test_resume_equals_uninterrupted(full_run, tmp_path):
    d_full, _ = full_run
    d = tmp_path / "half"
    _train(BASE + ["total_steps=128", f"logging.run_dir={d}"])  # 4 epochs
    assert len(_rows(d)) == 4
    s = _train(["resume=" + str(d), "total_steps=256"])
    assert s["exit_code"] == 0
    full, resumed = _rows(d_full), _rows(d)
    assert len(resumed) == len(full) == 8
    for a, b in zip(full, resumed):
        for k in a:
            assert a[k] == b[k], (a["epoch"], k, a[k], b[k])


def test_resume_may_change_num_eval_envs(tmp_path):
    """num_eval_envs is run-neutral (RESUME_MUTABLE and checkpoint.RESUMABLE_CHANGES agree)."""
    d = tmp_path / "r"
    _train(BASE + ["total_steps=64", f"logging.run_dir={d}"])
    s = _train(["resume=" + str(d), "total_steps=128", "num_eval_envs=3"])
    assert s["exit_code"] == 0 and s["epochs"] == 4 and len(_rows(d)) == 4


def test_session_check_restores_without_writing(full_run):
    """RunSession.check resolves resume=, validates and restores the state; it writes nothing."""
    d, _ = full_run
    before = _snapshot(d)
    overrides = ["resume=" + str(d), "total_steps=320"]  # 10 epochs: 2 more to train
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        s = run_cli.RunSession(compose("config", overrides=overrides), overrides)
        s.check()
    assert s.run_dir == d and s.config.num_epochs == 10 and s.config.env == "probe_reach"
    assert (s.resume_epoch, s.start_chunk, s.step, s.skipped) == (8, 4, 8, [])
    assert not s.already_finished()
    assert _snapshot(d) == before


def test_existing_run_dir_is_refused_and_untouched(full_run):
    d, _ = full_run
    before = _snapshot(d)
    with pytest.raises(UserError, match="already holds a run"):
        _train(BASE + ["total_steps=64", f"logging.run_dir={d}"])
    assert _snapshot(d) == before


def test_resume_of_a_finished_run_changes_nothing(full_run, capsys):
    d, _ = full_run
    before = _snapshot(d)
    s = _train(["resume=" + str(d)])
    assert s["exit_code"] == 0 and s["already_finished"] and s["epochs"] == 8
    assert s["env_steps_per_run"] == 256 and s["status"] == "done"  # the run's own summary
    assert "already finished (8 epochs, 256 env steps per run); nothing changed" in (
        capsys.readouterr().out
    )
    assert _snapshot(d) == before  # summary.json, metrics.csv, checkpoints: untouched


def test_extending_a_run_shorter_than_one_chunk(tmp_path, capsys):
    """1 epoch (its chunk was 1 epoch), extended to 3: it continues in chunks of 1 epoch, and
    each epoch trains as in a run that never stopped (chunks of 2)."""
    d, ref = tmp_path / "short", tmp_path / "ref"
    assert _train(BASE + ["total_steps=32", f"logging.run_dir={d}"])["epochs"] == 1
    s = _train(["resume=" + str(d), "total_steps=96"])
    assert s["exit_code"] == 0 and s["epochs"] == 3
    assert "fewer than one chunk: it continues in chunks of 1 to 3 epochs (96 env steps" in (
        capsys.readouterr().out
    )
    assert _train(BASE + ["total_steps=96", f"logging.run_dir={ref}"])["epochs"] == 4
    got, want = _rows(d), _rows(ref)[:3]
    assert [r["epoch"] for r in got] == ["1", "2", "3"]
    for g, w in zip(got, want):
        for k in ("train/episode_return", "train/approx_kl", "train/policy_loss"):
            assert float(g[k]) == pytest.approx(float(w[k]), rel=1e-5, abs=1e-7), (g["epoch"], k)


def test_resume_with_other_env_is_refused(full_run):
    d, _ = full_run
    before = _snapshot(d)
    with pytest.raises(UserError, match="env.name"):
        _train(["resume=" + str(d), "env=probe_value"])
    assert _snapshot(d) == before


BAD = [
    (["lfd.ratio=1.5"], "lfd.ratio"),
    (["lfd.ratio=-0.1"], "lfd.ratio"),
    (["ppo.num_envs=0"], "ppo.num_envs"),
    (["ppo.num_minibatches=3"], "divisible"),
    (["total_steps=-5"], "total_steps"),
    (["seeds=0"], "seeds"),
    (["lfd.num_clusters=0"], "num_clusters"),
    (["lfd.ratio=0.2", "lfd.num_clusters=100000"], "num_clusters"),
    (["lfd.threshold_mode=median"], "threshold_mode"),
    (["ppo.gamma=1.5"], "gamma"),
    (["ppo.activation=sigmoid"], "activation"),
    (["+env.overrides.bogus=1"], "bogus"),
    (["num_devices=64"], "num_devices"),
    (["lfd.ratio=0.2", "lfd.demos=/nonexistent/demos.npz"], "does not exist"),
    (["resume=/nonexistent/run"], "no run there"),
    (["matmul_precision=fast"], "matmul_precision"),
    (["ppo.network_precision=fp8"], r"ppo.network_precision must be one of default, high, highest"),
    (["time_limit_s=0"], "time_limit_s must be > 0"),
    (["env.diverged_obs_limit=-1"], r"env.diverged_obs_limit must be a number > 0 or null"),
    (["ppo.obs_clip=0"], r"ppo.obs_clip must be > 0 or null"),
    (["lfd.action_limit=1.5"], r"lfd.action_limit must be in \(0, 1\], got 1.5"),
    (["sweep.lfd.num_clusters=[4,8]"], r"sweep.lfd.num_clusters cannot be swept"),
    (["sweep.ppo.gamma=[0.9,2]"], r"sweep.ppo.gamma value 2: ppo.gamma must be in \[0, 1\]"),
    (["env=hopper", "+env.overrides.ls_iterations=0"], r"ls_iterations must be an integer >= 1"),
    (
        ["compilation_cache_dir=/proc/no/cache"],
        r"compilation_cache_dir=/proc/no/cache: cannot create",
    ),
]


@pytest.mark.parametrize("extra,match", BAD, ids=[b[0][0] for b in BAD])
def test_bad_inputs_fail_before_writing(tmp_path, extra, match):
    d = tmp_path / "run"
    with pytest.raises(UserError, match=match):
        _train(BASE + ["total_steps=64", f"logging.run_dir={d}"] + extra)
    assert not d.exists()


def test_missing_default_demos_are_recorded_from_the_shipped_expert(
    full_run, tmp_path, monkeypatch, capsys
):
    """lfd.ratio > 0 without lfd.demos and no demos/<env>/expert.npz: when the env ships an
    expert (demos/<env>/expert_ppo/policy) the dataset is recorded from it once, then used."""
    from demoppo_jax import checkpoint as ckpt
    from demoppo_jax import demos

    ckpt.export_policy(full_run[0], tmp_path / "demos/probe_reach/expert_ppo/policy")
    monkeypatch.chdir(tmp_path)
    d = tmp_path / "run"
    summary = _train(BASE + ["total_steps=64", "lfd.ratio=0.5", f"logging.run_dir={d}"])
    assert summary["exit_code"] == 0
    assert "recording it once" in capsys.readouterr().out
    ds = demos.load(tmp_path / "demos/probe_reach/expert.npz")
    assert ds.meta["num_episodes"] == 100 and ds.meta["env"] == "probe_reach"
    assert (d / "summary.json").exists()
    assert ckpt.load_policy_params(d)[3]["epoch"] == 2  # separate D_p steps' state restores


def test_second_start_and_resume_load_their_programs(tmp_path):
    """Three processes, one cache directory: the first compiles and stores its programs; an
    identical run and a resume of the first load them (stored executables: no tracing, no
    compile); the identical run compiles nothing at all."""
    cache = tmp_path / "xla"
    args = [a for a in BASE if not a.startswith("compilation_cache_dir")]
    args += ["total_steps=64", f"compilation_cache_dir={cache}"]
    repo = Path(run_cli.__file__).parents[1]
    # every program is written, not only those that took > 1 s to compile (JAX's default): a
    # program near that threshold would otherwise be written by whichever start compiled it slower
    env = {**os.environ, "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0"}
    seen = []
    runs = [[f"logging.run_dir={tmp_path / 'run0'}"], [f"logging.run_dir={tmp_path / 'run1'}"],
            [f"resume={tmp_path / 'run0'}", "total_steps=96"]]  # fmt: skip
    for extra, d in zip(runs, ("run0", "run1", "run0")):
        cmd = [sys.executable, "-m", "experiments.run", *args, *extra]
        subprocess.run(cmd, cwd=repo, env=env, check=True, capture_output=True, timeout=900)
        seen.append(json.loads((tmp_path / d / "summary.json").read_text())["compilation_cache"])
    first, second, resumed = seen
    assert first["dir"] == str(cache) and first["hits"] == 0 and first["written"] >= 1
    # the shared reset (num_envs = num_eval_envs), init, chunk and eval; a resume reads its
    # state's shapes from the stored reset and init programs
    for s in (first, second, resumed):
        assert s["executables_stored" if s is first else "executables_loaded"] == 4, s
        assert s["executables_loaded" if s is first else "executables_stored"] == 0, s
    assert second["written"] == 0 and second["hits"] >= 1, second  # (a resume also compiles
    # the restore's small programs, which the first start never ran)


def test_a_restored_state_lowers_to_the_fresh_states_programs(full_run):
    """A resumed run's chunk and eval programs are the fresh run's (same lowered text, so the
    same persistent-cache entry): the restored leaves are uncommitted and strongly typed, as
    the fresh state's are. A committed or weakly typed leaf changes the program."""
    d, _ = full_run
    overrides = ["resume=" + str(d), "total_steps=320"]
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        s = run_cli.RunSession(compose("config", overrides=overrides), overrides)
        s.check()
    t = s.trainer
    fresh = t.init_runs(t.run_keys(), t.run_ratios())
    chunk = lambda st: t.chunk.lower(st, t.demos).as_text()  # noqa: E731
    assert chunk(s.state) == chunk(fresh)
    key = jax.random.PRNGKey(0)
    assert t.evaluate.lower(s.state, key).as_text() == t.evaluate.lower(fresh, key).as_text()
    committed = jax.device_put(s.state, jax.devices()[0])
    assert chunk(committed) != chunk(fresh)  # what orbax alone returns


def test_sweep_runs_as_one_program_and_logs_each_runs_values(tmp_path):
    d = tmp_path / "sweep"
    sweep = ["sweep.ppo.clip_eps=[0.1,0.3]", "sweep.ppo.entropy_coef=[0,0.01]"]
    summary = _train(BASE + ["total_steps=64", "seeds=2", f"logging.run_dir={d}"] + sweep)
    assert summary["exit_code"] == 0
    rows = [r for r in _rows(d) if r["epoch"] == "1"]
    got = [(r["run"], r["seed"], r["ppo.clip_eps"], r["ppo.entropy_coef"]) for r in rows]
    assert got == [
        ("0", "0", "0.1", "0"), ("1", "0", "0.1", "0.01"), ("2", "0", "0.3", "0"),
        ("3", "0", "0.3", "0.01"), ("4", "1", "0.1", "0"), ("5", "1", "0.1", "0.01"),
        ("6", "1", "0.3", "0"), ("7", "1", "0.3", "0.01"),
    ]  # fmt: skip
    with pytest.raises(UserError, match="sweep.ppo.clip_eps"):  # a sweep is not resume-mutable
        _train(["resume=" + str(d), "sweep.ppo.clip_eps=[0.1,0.2]"])
    assert _train(["resume=" + str(d), "total_steps=128"])["epochs"] == 4  # swept state restored
    assert [r["ppo.clip_eps"] for r in _rows(d) if r["epoch"] == "4"] == ["0.1", "0.1", "0.3",
                                                                         "0.3"] * 2  # fmt: skip


@pytest.mark.parametrize(
    "argv,match",
    [
        (["env=antt"], r"Could not find 'env/antt'; valid: ant, hopper, humanoid"),
        (["lfd.ratoi=0.2"], r"unknown key lfd.ratoi; valid lfd keys: ratio, demos"),
        (["+bogus=1"], r"unknown key bogus; valid keys: env, ppo, lfd"),  # would be unread
        (["+lfd.ratoi=0.2"], r"unknown key lfd.ratoi; valid lfd keys: ratio, demos"),
        (["seeds=abc"], r"seeds=abc: Value 'abc' of type 'str' could not be converted"),
        (["lfd_sweep=[]"], r"lfd_sweep=\[\] sweeps nothing .* e\.g\. lfd_sweep=\[0,0\.4\]"),
    ],
)
def test_cli_bad_input_is_one_error_line_exit_2(argv, match, capsys):
    with pytest.raises(SystemExit) as exc:
        run_cli.cli(
            argv + ["env=probe_reach"] * (argv != ["env=antt"]) + ["compilation_cache_dir=null"]
        )
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    assert re.search(match, err[0]), err[0]


def test_typo_and_wrong_type_fail_at_compose():
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        with pytest.raises(Exception, match="ratoi"):
            compose("config", overrides=["lfd.ratoi=0.2"])
        with pytest.raises(Exception, match="seeds"):
            compose("config", overrides=["seeds=abc"])
        with pytest.raises(Exception, match="nope"):
            compose("config", overrides=["env=nope"])


def test_unwritable_run_dir(tmp_path):
    if os.geteuid() == 0:
        pytest.skip("root can write anywhere")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    with pytest.raises(UserError, match="not writable"):
        _train(BASE + [f"logging.run_dir={ro / 'x'}"])


def _run0_state(path):
    import jax

    from demoppo_jax import checkpoint as ckpt

    return jax.tree.map(lambda x: x[0], ckpt.load_policy_params(path)[3]["state"])


def test_init_from_starts_from_saved_networks(full_run, tmp_path, capsys):
    """Policy, value and normaliser come from a run dir (an exported policy: policy and
    normaliser; the value net starts fresh). Two epochs of tiny updates later the networks are
    still within a few Adam steps of the source's, far from a fresh (seed 1) init."""
    import jax
    import numpy as np

    from demoppo_jax import checkpoint as ckpt

    def gap(a, b):
        pairs = zip(jax.tree.leaves(a), jax.tree.leaves(b))
        return max(float(np.max(np.abs(x - y))) for x, y in pairs)

    src, _ = full_run
    before = _snapshot(src)
    s_src = _run0_state(src)
    exported = ckpt.export_policy(src, tmp_path / "p")
    for name, origin in (("from_run", src), ("from_export", exported)):
        d = tmp_path / name
        # another seed and rollout shape (4 envs, not 2): only the networks must match
        s = _train(BASE + ["total_steps=128", "ppo.num_envs=4", "seed=1", f"logging.run_dir={d}",
                           f"init_from={origin}"])  # fmt: skip
        assert s["exit_code"] == 0 and s["epochs"] == 2
        assert f"networks from {origin} (epoch 8, 256 steps)" in capsys.readouterr().out
        s_new = _run0_state(d)
        assert gap(s_new.policy_params, s_src.policy_params) < 0.01  # 8 Adam steps of lr 3e-4
        value_gap = gap(s_new.value_params, s_src.value_params)
        assert (value_gap < 0.03) if origin == src else (value_gap > 0.1), (name, value_gap)
        assert int(s_new.normalizer.count) == int(s_src.normalizer.count) + 128  # continued
    assert _snapshot(src) == before  # the source is only read


@pytest.mark.parametrize(
    "extra,match",
    [
        (["ppo.policy_hidden=[8,8]"], r"policy_params do not fit .*saved .*\(16,\).* needed"),
        (["env=probe_value"], "do not fit"),
    ],
    ids=["other_width", "other_env"],
)
def test_init_from_mismatch_fails_before_writing(full_run, tmp_path, extra, match):
    src, _ = full_run
    d = tmp_path / "run"
    with pytest.raises(UserError, match="init_from=.*" + match):
        _train(BASE + ["total_steps=64", f"logging.run_dir={d}", f"init_from={src}"] + extra)
    assert not d.exists()


def test_init_from_missing_path_fails_before_writing(tmp_path):
    d = tmp_path / "run"
    with pytest.raises(UserError, match="init_from=/nonexistent/run"):
        _train(BASE + ["total_steps=64", f"logging.run_dir={d}", "init_from=/nonexistent/run"])
    assert not d.exists()


def test_added_keys_only_inside_free_form_dicts():
    """``+key=v`` adds keys to free-form dicts (env.overrides, several at once); elsewhere a key
    the config lacks is refused, not added unread."""
    from demoppo_jax.experiments.common import _check_added_keys

    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        _check_added_keys("config", ["env=hopper", "+env.overrides.solver_iterations=1",
                                     "+env.overrides.ls_iterations=4", "seeds=2"])  # fmt: skip
        bad_added = {"+bogus.x=1": "unknown key bogus.x; valid keys: env, ppo",
                     "+logging.bogus=1": "unknown key logging.bogus; valid logging"}  # fmt: skip
        for bad, match in bad_added.items():
            with pytest.raises(UserError, match=match):
                _check_added_keys("config", ["+env.overrides.x=1", bad])


def test_resume_refuses_a_metrics_csv_cut_off_before_its_checkpoint(full_run, tmp_path, capsys):
    """Rows cut off (epochs 4-8 gone, a half-written line at the end): resume names the gap and
    changes nothing, instead of continuing with the epochs missing."""
    import shutil

    d = tmp_path / "cut"
    shutil.copytree(full_run[0], d)
    lines = (d / "metrics.csv").read_text().splitlines(keepends=True)
    kept = [lines[0]] + [ln for ln in lines[1:] if int(ln.split(",", 1)[0]) <= 3]
    (d / "metrics.csv").write_text("".join(kept) + lines[-1][: len(lines[-1]) // 2])
    before = _snapshot(d)
    with pytest.raises(SystemExit) as exc:
        run_cli.cli([f"resume={d}", "total_steps=512", "compilation_cache_dir=null"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "metrics.csv lacks epoch(s) 4-8 of run 0 (5 of the 8 that checkpoint 8 covers" in err
    assert _snapshot(d) == before


@pytest.mark.parametrize("body, code", [("print('out')", 0), ("raise SystemExit(3)", 3)])
def test_cli_entry_exits_with_its_status_without_interpreter_teardown(body, code):
    """The CLIs end through ``exit_after``: output flushed, the status kept, and no teardown
    (where a library thread calling into a finalising interpreter can abort the process)."""
    prog = (
        "import atexit, sys\n"
        "from demoppo_jax.experiments.common import exit_after\n"
        "atexit.register(lambda: print('teardown ran'))\n"
        "def entry():\n"
        "    sys.stdout.write('partial line, no newline')\n"
        f"    {body}\n"
        "exit_after(entry)\n"
    )
    p = subprocess.run([sys.executable, "-c", prog], capture_output=True, text=True, timeout=120)
    assert p.returncode == code, p.stderr
    assert p.stdout.startswith("partial line, no newline") and "teardown ran" not in p.stdout
