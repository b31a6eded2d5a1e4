"""make_demos: a tiny expert (ours or Brax SAC) on the probe env gives a round-tripping dataset."""

from __future__ import annotations

import json

import numpy as np
import pytest

from demoppo_jax import checkpoint as ckpt
from demoppo_jax import demos
from demoppo_jax.experiments import make_demos
from demoppo_jax.guidance.base import frames_from_dataset


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_tiny_expert_roundtrip(tmp_path, algo, capsys):
    out = tmp_path / "probe.npz"
    args = [
        "env=probe_reach",
        f"expert.algo={algo}",
        "episodes=3",
        f"out={out}",
        f"expert.dir={tmp_path / 'expert'}",
    ]
    if algo == "ppo":
        args += [
            "expert.total_steps=256",
            'expert.ppo_overrides=["preset=tiny","logging.progress=false","num_eval_envs=0"]',
        ]
    else:
        args += [
            "expert.total_steps=600",
            "expert.sac.num_envs=4",
            "expert.sac.batch_size=16",
            "expert.sac.min_replay_size=32",
            "expert.sac.grad_updates_per_step=1",
        ]
    make_demos.main(args)
    ds = demos.load(out, env="probe_reach")
    assert ds.num_frames == 3 * 8 and ds.meta["num_episodes"] == 3
    assert ds.meta["expert"]["algo"] == algo and ds.meta["expert"]["train_steps"] > 0
    assert np.isfinite(ds.meta["return_mean"])
    assert demos.bad_frames(ds) is None and frames_from_dataset(ds).bad is None  # not a mix
    if algo == "sac":
        assert (tmp_path / "expert" / "learning_curve.png").is_file()
    # Regenerate from the saved expert: same policy, same seed -> identical frames.
    out2 = tmp_path / "again.npz"
    make_demos.main(
        [
            "env=probe_reach",
            f"expert.algo={algo}",
            f"expert.checkpoint={tmp_path / 'expert'}",
            "episodes=3",
            f"out={out2}",
        ]
    )
    ds2 = demos.load(out2, env="probe_reach")
    np.testing.assert_array_equal(np.asarray(ds.action), np.asarray(ds2.action))
    if algo == "ppo":  # ... and from the exported policy alone: identical frames again
        policy_dir = tmp_path / "expert" / "policy"
        assert ckpt.is_exported_policy(policy_dir)
        out3 = tmp_path / "from_policy.npz"
        make_demos.main(["env=probe_reach", f"expert.checkpoint={policy_dir}", "episodes=3",
                         f"out={out3}"])  # fmt: skip
        ds3 = demos.load(out3, env="probe_reach")
        np.testing.assert_array_equal(np.asarray(ds.action), np.asarray(ds3.action))
        assert ds3.meta["expert"]["train_steps"] == ds.meta["expert"]["train_steps"]
        # demonstrations that are not all good: 2 of 4 episodes from a bad policy, in a random
        # episode order, described in the header
        for policy in ("random", "noise", "checkpoint"):
            out4 = tmp_path / f"mixed_{policy}.npz"
            weak = [f"mix.checkpoint={tmp_path / 'expert'}"] if policy == "checkpoint" else []
            make_demos.main(["env=probe_reach", f"expert.checkpoint={policy_dir}", "episodes=4",
                             f"out={out4}", "mix.share=0.5", f"mix.policy={policy}",
                             "mix.noise_std=0.5", *weak])  # fmt: skip
            ds4 = demos.load(out4, env="probe_reach")
            mix = ds4.meta["expert"]["mix"]
            assert ds4.meta["num_episodes"] == 4 and ds4.num_frames == 4 * 8
            assert mix["policy"] == policy and mix["bad_episodes"] == 2 and mix["share"] == 0.5
            assert ("noise_std" in mix) == (policy == "noise")
            if policy == "checkpoint":  # the expert's own run as the "weak" policy: its actions
                assert mix["checkpoint"] == str(tmp_path / "expert")
                assert mix["checkpoint_train_steps"] == ds.meta["expert"]["train_steps"]
                fn, _, _ = ckpt.load_policy(policy_dir)
                np.testing.assert_allclose(np.asarray(ds4.action),
                                           np.asarray(fn(np.asarray(ds4.obs))), atol=1e-6)
            else:
                assert mix["bad_return_mean"] < mix["expert_return_mean"]
            ids = np.asarray(ds4.episode_id)
            assert sorted(set(ids.tolist())) == [0, 1, 2, 3] and np.all(np.diff(ids) >= 0)
            bad_ids = mix["bad_episode_ids"]  # the bad episodes' new ids, and their frames
            assert len(bad_ids) == 2 and set(bad_ids) <= {0, 1, 2, 3}
            np.testing.assert_array_equal(demos.bad_frames(ds4), np.isin(ids, bad_ids))
            np.testing.assert_array_equal(frames_from_dataset(ds4).bad, np.isin(ids, bad_ids))
            returns = np.asarray(ds4.meta["episode_returns"])
            assert np.mean(returns[bad_ids]) == pytest.approx(mix["bad_return_mean"], rel=1e-5)
    out = capsys.readouterr().out
    assert "demos:" in out
    if algo == "ppo":
        assert "; 2 from the checkpoint policy, return " in out


def test_bad_algo_and_missing_checkpoint(tmp_path):
    with pytest.raises(SystemExit):
        make_demos.main(["env=probe_reach", "expert.algo=dqn", f"out={tmp_path / 'x.npz'}"])
    with pytest.raises(SystemExit):
        make_demos.main(
            [
                "env=probe_reach",
                f"expert.checkpoint={tmp_path / 'none'}",
                f"out={tmp_path / 'x.npz'}",
            ]
        )
    assert not (tmp_path / "x.npz").exists()


@pytest.mark.parametrize("arg,match", [
    ("mix.share=1.0", "mix.share must be in [0, 1), got 1.0"),
    ("mix.policy=bad", "mix.policy must be one of noise, random, checkpoint, got 'bad'"),
    ("mix.noise_std=0", "mix.noise_std must be > 0, got 0"),
    ("mix.policy=checkpoint", "mix.policy=checkpoint needs mix.checkpoint=<a run directory"),
    ("mix.checkpoint=runs/x",
     "mix.checkpoint and mix.checkpoint_step are for mix.policy=checkpoint"),
    ("mix.policy=checkpoint mix.checkpoint=/no/such/run",
     "mix.checkpoint=/no/such/run does not exist"),
    ("mix.policy=checkpoint mix.checkpoint=. mix.checkpoint_step=-1",
     "mix.checkpoint_step must be a checkpoint's epoch (an int >= 0) or null, got -1"),
    ("episodes=0", "episodes must be >= 1, got 0"),
])  # fmt: skip
def test_bad_mix_and_counts_are_refused_before_recording(tmp_path, capsys, arg, match):
    with pytest.raises(SystemExit):
        make_demos.main(["env=probe_reach", *arg.split(), f"out={tmp_path / 'x.npz'}"])
    assert match in capsys.readouterr().err and not (tmp_path / "x.npz").exists()


def test_expert_trains_on_the_recorded_env_config(tmp_path):
    out = tmp_path / "probe.npz"
    tiny = 'expert.ppo_overrides=["preset=tiny","logging.progress=false","num_eval_envs=0"]'
    expert = f"expert.dir={tmp_path / 'expert'}"
    make_demos.main(["env=probe_reach", "env.episode_length=6", "episodes=2", f"out={out}",
                     expert, "expert.total_steps=256", tiny])  # fmt: skip
    trained = json.loads((tmp_path / "expert" / "train_config.json").read_text())
    assert trained["episode_length"] == 6
    assert demos.load(out, env="probe_reach").num_frames == 2 * 6


def test_scripted_expert_errors_name_the_envs_that_have_one(tmp_path, capsys):
    for extra, match in (
        (["env=probe_reach"], "env 'probe_reach' has no scripted expert (envs with one: jaka)"),
        (["env=jaka", f"expert.checkpoint={tmp_path}"], "a scripted one has none"),
        (["env=jaka", "+expert.scripted.safe_x=1"], "['safe_x'] are not arguments of jaka's"),
        (
            ["env=jaka", "+expert.scripted.safe_y=up"],
            "values must be numbers, got {'safe_y': 'up'}",
        ),
    ):
        with pytest.raises(SystemExit):
            make_demos.main(extra + ["expert.algo=scripted", f"out={tmp_path / 'x.npz'}"])
        assert match in capsys.readouterr().err
    assert not (tmp_path / "x.npz").exists()


def test_plot_curves_figure_size_and_legend(tmp_path, monkeypatch):
    """One panel at 6 x 4 in and 110 dpi is 660 x 440 px; unlabelled curves get no legend."""
    from matplotlib.axes import Axes
    from PIL import Image

    from demoppo_jax.experiments.logger import Curve, plot_curves

    legends = []
    monkeypatch.setattr(Axes, "legend", lambda self, *a, **k: legends.append(k))
    path = plot_curves(tmp_path / "a.png", [("", [Curve([0, 1], [2, 3])])], "SAC", "return")
    assert Image.open(path).size == (660, 440) and legends == []
    two = [("a", [Curve([0, 1], [2, 3], "x", ([1, 2], [3, 4]))]), ("b", [])]
    path = plot_curves(tmp_path / "b.png", two, "t", "y", figsize=(11, 4.2))
    assert Image.open(path).size == (1210, 462) and legends == [{"fontsize": 7}]


def test_existing_dataset_and_expert_are_never_replaced_unasked(tmp_path, capsys):
    """A dataset or an expert already there is refused before any training, and left as it was."""
    out, expert = tmp_path / "probe.npz", tmp_path / "expert"
    out.write_bytes(b"kept")
    expert.mkdir()
    (expert / "summary.json").write_text("{}")
    base = ["env=probe_reach", "expert.total_steps=256"]
    for args, match in (
        ([f"out={out}"], "exists; pass out=<another file>, or overwrite=true"),
        ([f"out={tmp_path / 'new.npz'}", f"expert.dir={expert}"], "already holds an expert"),
    ):
        with pytest.raises(SystemExit) as e:
            make_demos.main(base + args)
        assert e.value.code == 2 and match in capsys.readouterr().err
    assert out.read_bytes() == b"kept" and (expert / "summary.json").read_text() == "{}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["expert", "probe.npz"]
