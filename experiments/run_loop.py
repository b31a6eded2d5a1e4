"""experiments.run's host loop: outputs, the chunk loop with its signals, checkpoint cadence
and progress bar, then status, summary.json and the printed results. Steps of
``experiments.run.RunSession``."""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from pathlib import Path

import numpy as np

from demoppo_jax import checkpoint as ckpt
from demoppo_jax.experiments.common import cache_counts


def _clock(seconds: float) -> str:
    """12.3 -> "0:12", 3725 -> "1:02:05"."""
    m, sec = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m}:{sec:02d}"


class HostLoop:
    """RunSession's host-side steps: ``open_outputs``, ``train_chunks`` and ``finish``."""

    def open_outputs(self) -> None:
        """Metrics logger, checkpointer and (logging.progress) the progress bar."""
        from demoppo_jax.experiments.logger import RunLogger

        cfg, config = self.cfg, self.config
        runs = range(config.num_runs)
        seeds = [config.run_seed(r) for r in runs]
        ratios = [config.ratios[r % len(config.grid)] for r in runs]
        values = [
            {**({"variant": config.run_variant(r)} if config.variants else {}),
             **{k: v for k, v in config.run_values(r).items() if k != "lfd.ratio"}}
            for r in runs
        ]  # fmt: skip
        from demoppo_jax.guidance import label

        self.logger = RunLogger(
            self.run_dir, seeds, ratios, config.steps_per_epoch, cfg.logging.tensorboard,
            self.resume_epoch, values, label(config.lfd.method),
        )  # fmt: skip
        self.saver = ckpt.Checkpointer(self.run_dir, keep=cfg.logging.keep_checkpoints)
        self.n_chunks = config.num_epochs // config.chunk_epochs
        self.bar = None
        if cfg.logging.progress:
            from tqdm import tqdm

            self.bar = tqdm(
                total=config.num_epochs * config.steps_per_epoch,
                initial=self.start_chunk * config.chunk_epochs * config.steps_per_epoch,
                unit="step",
                unit_scale=True,
                dynamic_ncols=True,
                file=sys.stdout,
                # no tqdm rate or ETA: both would count the first chunk's compile in
                bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}{postfix}]",
            )

    # the chunk loop

    def train_chunks(self) -> None:
        """Runs the remaining chunks; SIGINT/SIGTERM and the time limit stop after a chunk,
        with a checkpoint. Non-finite values end it with exit code 3."""
        from demoppo_jax.loop import NonFiniteError, run_chunks

        old = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        self.saved_chunk, self.saved_epoch = self.start_chunk - 1, self.resume_epoch
        self.t_start = time.perf_counter()
        wakeup = self._stop_at_once_until_first_chunk()
        print("compiling the training chunk (the first one waits for it) ...", flush=True)
        try:
            self.state, _ = run_chunks(
                self.trainer,
                self.state,
                start_chunk=self.start_chunk,
                num_chunks=self.n_chunks,
                on_chunk=self._on_chunk,
                should_stop=lambda: bool(self.stop_signal or self.time_limit_hit),
            )
            res = self.last
            # a signal that came after this chunk's checkpoint decision
            if self.stop_signal and res is not None and self.saved_chunk != res.chunk:
                self._save(res, self.state)
        except NonFiniteError as e:
            ep, where = self.saved_epoch, self.run_dir / "checkpoints"
            kept = "no checkpoint" if ep is None else f"checkpoint {ep} in {where}"
            self.error = str(e)
            print(
                f"\nerror: {e}. Kept untouched: {kept} and metrics.csv up to the last good chunk; "
                f"once the cause is fixed, resume={self.run_dir} continues from it",
                file=sys.stderr,
            )
            self.code = 3
        finally:
            for s, h in old.items():
                signal.signal(s, h)
            signal.set_wakeup_fd(wakeup)
            r, w, watcher = self._wakeup
            w.close()  # the watcher reads EOF and returns; then its socket can go
            watcher.join(timeout=5)
            r.close()
            if self.bar is not None:
                self.bar.close()
            self.saver.close()
            self.logger.close()

    def _stop_at_once_until_first_chunk(self):
        """Until the first chunk of this process has finished there is nothing new to save, and a
        Python signal handler would only run once the compile returns (minutes): a signal then
        ends the process at once, from a thread woken by ``signal.set_wakeup_fd``. Returns the
        previous wakeup fd (restored after the loop)."""
        import socket
        import threading

        r, w = socket.socketpair()
        w.setblocking(False)
        previous = signal.set_wakeup_fd(w.fileno())

        def watch():
            while True:
                data = r.recv(1)
                if not data or self.last is not None:
                    return
                if data[0] in (signal.SIGINT, signal.SIGTERM):
                    kept = ("nothing was saved" if self.saved_epoch is None else
                            f"checkpoint {self.saved_epoch} is kept")  # fmt: skip
                    try:
                        print(
                            f"\nsignal {data[0]} before the first chunk finished: stopping "
                            f"now ({kept}; resume={self.run_dir} continues)",
                            flush=True,
                        )
                    except (OSError, ValueError):  # stdout gone (| tee, then Ctrl-C)
                        pass
                    os._exit(128 + data[0])

        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
        self._wakeup = (r, w, watcher)
        return previous

    def _on_signal(self, signum, _frame) -> None:
        self.stop_signal = signum
        signal.signal(signum, signal.SIG_DFL)  # a second signal kills at once
        print(f"\nsignal {signum}: finishing the current chunk, then checkpointing", flush=True)

    def _save(self, res, state) -> None:
        progress = {"chunk": res.chunk, "epoch": res.epoch_end, "env_steps": res.env_steps}
        self.saver.save(res.epoch_end, state, self.config, progress)
        self.saved_chunk, self.saved_epoch = res.chunk, res.epoch_end

    def _on_chunk(self, res, state) -> None:
        self.logger.log_chunk(res)
        if self.last is None:
            self.first_chunk_s = time.perf_counter() - self.t_session
        self.last = res
        if self.limit is not None and time.perf_counter() - self.t_start >= self.limit:
            self.time_limit_hit = True
        if self._checkpoint_due(res):
            self._save(res, state)
        if self.bar is not None:  # last: a signal from here on is saved after the loop
            self._show_progress(res)

    def _checkpoint_due(self, res) -> bool:
        return bool(
            (res.chunk + 1) % self.cfg.logging.checkpoint_every == 0
            or res.chunk == self.n_chunks - 1
            or self.stop_signal
            or self.time_limit_hit
        )

    def _show_progress(self, res) -> None:
        config = self.config
        ev = res.eval_metrics.get("eval/episode_reward")
        tr = res.metrics["train/episode_return"][:, -1]
        sps = config.steps_per_epoch * config.chunk_epochs * config.num_runs / res.seconds
        post = {"steps/s": f"{sps:,.0f}"}
        finite = np.isfinite(np.asarray(tr))  # no episode ended in some run's last epoch: NaN
        mean_tr = float(np.asarray(tr)[finite].mean()) if finite.any() else None
        post["train_return"] = "-" if mean_tr is None else f"{mean_tr:.1f}"
        if ev is not None:
            post["eval_return"] = f"{float(ev.mean()):.1f}"
        guided = np.asarray([config.ratios[r % len(config.grid)] > 0
                             for r in range(config.num_runs)])  # fmt: skip
        if "lfd/selected_frac" in res.metrics and guided.any():  # the guided runs' mean only
            sel = np.asarray(res.metrics["lfd/selected_frac"][:, -1])[guided]
            post["lfd_sel"] = f"{float(sel.mean()):.2f}"
        # the time left at this chunk's pace (tqdm's own rate counts the first compile in)
        left = (config.num_epochs - res.epoch_end) * config.steps_per_epoch * config.num_runs
        post["eta"] = _clock(left / sps) if sps > 0 else "-"
        self.bar.set_postfix(post)
        self.bar.update(config.chunk_epochs * config.steps_per_epoch)

    # the end

    def status(self) -> str:
        if self.code == 3:
            return "nonfinite"
        if self.stop_signal:
            return "interrupted"
        return "time_limit" if self.time_limit_hit else "done"

    def summary(self) -> dict:
        """summary.json's content."""
        last, cache = self.last, cache_counts()
        return {
            "run_dir": str(self.run_dir.absolute()),
            "env": self.config.env,
            "epochs": last.epoch_end if last else self.resume_epoch,
            "env_steps_per_run": last.env_steps if last else None,
            "wall_s": time.perf_counter() - self.t_start,
            "interrupted": self.stop_signal is not None,
            "status": self.status(),
            "error": self.error,
            "last_checkpoint": self.saved_epoch,
            "eval_return": {k: v.tolist() for k, v in last.eval_metrics.items()} if last else {},
            "first_chunk_s": self.first_chunk_s,
            "compilation_cache": None
            if cache is None
            else {
                "dir": str(Path(self.cfg.compilation_cache_dir).expanduser()),
                **{k: round(cache[k] - self.cache_start[k], 3) for k in cache},
            },
        }

    def finish(self) -> dict:
        """Plots the learning curve, writes summary.json and prints where things are."""
        run_dir = self.run_dir
        png = (
            self.logger.plot(title=f"{self.config.env}: {run_dir.name}")
            if self.cfg.logging.plot
            else None
        )
        summary = self.summary()
        ckpt.write_atomic(run_dir / "summary.json", json.dumps(summary, indent=2))
        resume_hint = (
            f"(checkpoint {self.saved_epoch}); continue with: "
            f"python -m experiments.run resume={run_dir}"
        )
        if self.stop_signal and self.code == 0:
            print(
                f"interrupted by signal {self.stop_signal} after epoch {summary['epochs']} "
                + resume_hint
            )
        if summary["status"] == "time_limit":
            print(
                f"time limit of {self.limit:g} s reached after epoch {summary['epochs']} "
                + resume_hint
            )
        print(
            f"results: {run_dir.absolute()} (metrics.csv, checkpoints/, "
            f"{'learning_curve.png, ' if png else ''}tb/, summary.json)"
        )
        c = summary["compilation_cache"]
        how = ""
        if c:
            how = (f"; compilation cache: {c['hits']} loaded, {c['written']} written; "
                   f"stored executables: {c['executables_loaded']} loaded, "
                   f"{c['executables_stored']} new")  # fmt: skip
        if self.first_chunk_s is not None:
            print(
                f"first chunk after {self.first_chunk_s:.1f} s (config, init and compile "
                f"included{how})"
            )
        self._print_eval()
        summary["exit_code"] = self.code
        return summary

    def _print_eval(self) -> None:
        """The final eval return: over all runs, per method, and the demonstrations'."""
        last = self.last
        if not (last and "eval/episode_reward" in last.eval_metrics):
            return
        r = np.asarray(last.eval_metrics["eval/episode_reward"])
        print(f"final eval return: {r.mean():.2f} ± {r.std():.2f} over {len(r)} run(s)")
        by_method: dict[str, list[int]] = {}
        for i in range(self.config.num_runs):
            by_method.setdefault(self.logger.method_of(i), []).append(i)
        if len(by_method) > 1:
            for name, idx in by_method.items():
                v = r[idx]
                print(f"  {name}: {v.mean():.2f} ± {v.std():.2f} ({len(idx)} runs)")
        info = self.demo_info
        if info.get("expert_return") is not None:
            print(f"  the demonstrations ({info['path']}, {info['episodes']} episodes) "
                  f"return {info['expert_return']:.1f} per episode")  # fmt: skip
