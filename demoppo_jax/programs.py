"""A ``Trainer``'s runs and their compiled programs, over ``ppo``'s pure epoch.

A run starts with ``init`` (and the method's ``pretrain``) and scans its epochs
(``run_epochs``). ``chunk`` is jit(vmap(scan(epoch))) over the runs (``utils.over_runs``);
``init_runs`` and ``evaluate`` are their batched start and evaluation. Their MJX resets come
from one shared reset program (``resets``), the chunks' reset pools from ``chunk_pools``. Each
program is kept on disk (``executables``), so a second start skips its trace and compile.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import NamedSharding, PartitionSpec

from demoppo_jax import acting, executables
from demoppo_jax.envs.wrappers import compiler_options, known_options, strong
from demoppo_jax.guidance.base import DemoFrames
from demoppo_jax.ppo import PPO, TrainingState
from demoppo_jax.utils import keep_where, over_runs

# CPU compile options for programs that run once (a plain init) or a few times per chunk for a
# few milliseconds (the MJX reset): a start waits for their compile, not their run (hopper's
# reset of 10 x 4 envs: 18.6 s -> 5.3 s to compile, 5 -> 22 ms to run; bench/reset_compile.py)
CHEAP_CPU_COMPILE = {"xla_cpu_use_fusion_emitters": False, "xla_backend_optimization_level": 0}
# the most a chunk's reset pools may take when computed outside its program (Trainer.chunk)
POOL_BYTES = 256 << 20


def _cheap_compile() -> dict | None:
    return known_options(CHEAP_CPU_COMPILE) if jax.default_backend() == "cpu" else None


def _abstract(x) -> jax.ShapeDtypeStruct:
    """An array's shape, dtype and weak type (its sharding only where it is committed: what a
    lowering for it must know to be the one a call of the array reuses)."""
    a = jax.typeof(x)
    sharding = x.sharding if getattr(x, "committed", False) else None
    return jax.ShapeDtypeStruct(a.shape, a.dtype, weak_type=a.weak_type, sharding=sharding)


def _jit_pair(fn, options: dict | None, **jit_kw):
    """(jit(fn) compiled with ``options``, the plain jit for nested calls, where compile options
    cannot go; None when there are no options: two equal jits would share one cache)."""
    jitted = jax.jit(fn, compiler_options=options, **jit_kw)
    return jitted, (None if not options else jax.jit(fn, **jit_kw))


@dataclasses.dataclass(frozen=True)
class Programs(PPO):
    """``PPO``'s runs: their start, their epochs scanned, and the jitted programs over them
    (runs axis first), each cached here."""

    # ----- pure, single-run functions ---------------------------------------------------
    def init(self, key: jax.Array, lfd_ratio: float | jax.Array | None = None, hparams=None,
             initial=None) -> TrainingState:  # fmt: skip
        """One run's state; ``hparams``: its swept settings (default: grid point 0's);
        ``initial``: its envs' ``initial_states(env_keys(key))``, computed elsewhere."""
        env_state = self.env.reset(self.env_keys(key), initial)
        key, k_net, _ = jax.random.split(key, 3)
        pp, vp = self.networks.init(k_net)
        if hparams is None:
            hparams = {k: v[0] for k, v in self.run_hparams().items()}
        ptx, vtx = self._optimizers(hparams)
        ratio = self.config.lfd.ratio if lfd_ratio is None else lfd_ratio
        return TrainingState(
            policy_params=pp,
            value_params=vp,
            policy_opt_state=ptx.init(pp),
            value_opt_state=vtx.init(vp),
            normalizer=self.networks.init_normalizer(),
            env_state=env_state,
            key=key,
            epoch=jnp.zeros((), jnp.int32),
            lfd_ratio=jnp.asarray(ratio, jnp.float32),
            hparams=hparams,
            guidance=self.guidance.init_state(ptx, pp) if self._aux_rows else {},
        )

    def env_keys(self, key: jax.Array) -> jax.Array:
        """The [num_envs, 2] reset keys of the run whose key is ``key``."""
        return jax.random.split(jax.random.split(key, 3)[2], self.config.ppo.num_envs)

    def pretrain(self, ts: TrainingState, demos: DemoFrames | None) -> TrainingState:
        """The method's pre-training before the first epoch (behaviour cloning), in runs whose
        ratio is > 0; a state as ``init`` made it otherwise."""
        if demos is None or not self.guidance.pretrains():
            return ts
        key, k_bc = jax.random.split(ts.key)
        pp, norm, bc = self.guidance.pretrain(k_bc, ts.policy_params, ts.normalizer, demos,
                                              ts.hparams)  # fmt: skip
        ptx, _ = self._optimizers(ts.hparams)
        new = ts.replace(policy_params=pp, normalizer=norm, policy_opt_state=ptx.init(pp),
                         key=key, guidance={**ts.guidance, "bc_loss": bc})  # fmt: skip
        old = ts.replace(guidance={**ts.guidance, "bc_loss": jnp.full((2,), jnp.nan, jnp.float32)})
        return keep_where(ts.lfd_ratio <= 0, old, new)

    def run_epochs(self, ts: TrainingState, demos, num_epochs: int, pools=None):
        """``num_epochs`` epochs of one run in a lax.scan; metrics stacked [num_epochs].
        ``pools``: the epochs' reset-pool refreshes (``chunk_pools``), [num_epochs] each."""
        return jax.lax.scan(lambda s, p: self.epoch(s, demos, p), ts, pools, length=num_epochs)

    def train(self, key: jax.Array, lfd_ratio: float | jax.Array | None = None, hparams=None):
        """Pure full training of one run: ``jax.jit(jax.vmap(trainer.train))(keys)`` works."""
        ts = self.pretrain(self.init(key, lfd_ratio, hparams), self.demos)
        return self.run_epochs(ts, self.demos, self.config.num_epochs)

    def evaluate_one(self, policy_params, normalizer, key, initial=None):
        return acting.evaluate(
            self.env, self.networks, policy_params, normalizer, key,
            self.config.num_eval_envs, self.env.episode_length, initial,
        )  # fmt: skip

    # ----- batched, jitted entry points (runs axis first) -------------------------------
    def run_keys(self) -> jax.Array:
        """Per-run PRNG keys: run (seed i, grid point j) uses PRNGKey(seed + i)."""
        return jnp.stack(
            [jax.random.PRNGKey(self.config.run_seed(r)) for r in range(self.config.num_runs)]
        )

    def run_ratios(self) -> jax.Array:
        return jnp.asarray(np.tile(np.asarray(self.config.ratios, np.float32), self.config.seeds))

    def run_hparams(self) -> dict[str, jax.Array]:
        """Per-run swept settings other than the ratio: {key: [R]} (categorical: an index)."""
        out = {}
        for key in self.config.per_run_keys:
            if key == "lfd.ratio":
                continue
            vals, options = [g[key] for g in self.config.grid], self.config.options_of(key)
            if options:
                vals = np.asarray([options.index(v) for v in vals], np.int32)
            elif self.config.sweepable[key].type in (int, "int"):
                vals = np.asarray(vals, np.int32)
            else:
                vals = np.asarray(vals, np.float32)
            out[key] = jnp.asarray(np.tile(vals, self.config.seeds))
        return out

    @functools.cached_property
    def resets(self):
        """jit: reset keys [R, M, 2] -> the envs' fresh states [R, M, ...]: the one compiled MJX
        reset that init, eval and the chunks' reset pools share (one program for M = 2 x
        num_envs: init's and eval's first states and pools, two epochs' pools of a chunk),
        instead of MJX forwards inside each of their programs."""
        fn = jax.vmap(self.env.inner_reset)
        return self._stored(*_jit_pair(fn, _cheap_compile()), "reset")

    @functools.cached_property
    def _initial_keys(self):
        return jax.jit(jax.vmap(self.env.initial_keys))

    def initial_states(self, keys: jax.Array):
        """Reset keys [R, N, 2] -> the envs' first states and reset pool [R, 2N, ...]
        (``TrainingEnv.initial_states``), from the shared reset program."""
        return self.resets(self._initial_keys(keys))

    @functools.cached_property
    def _pool_keys(self):
        """jit: the envs' ``reset_rng`` [R, N, 2] -> a chunk's reset-pool refreshes: the epochs'
        next ``reset_rng`` [R, n, N, 2] and their pools' reset keys in pieces of [R, 2N, 2]
        (the reset program's shape; the last piece padded)."""
        n, b = self.config.chunk_epochs, self.config.ppo.num_envs

        def refresh(rng, _):  # as ``TrainingEnv.refresh`` draws them
            nxt, keys = self.env.pool_keys(rng)
            return nxt, (nxt, keys)

        def chain(rng):  # one run's n refreshes
            return jax.lax.scan(refresh, rng, None, length=n)[1]

        def fn(rng):
            rngs, keys = jax.vmap(chain)(rng)
            pieces = -(-n // 2)
            keys = keys.reshape(keys.shape[0], n * b, 2)
            keys = jnp.pad(keys, ((0, 0), (0, 2 * pieces * b - n * b), (0, 0)))
            return rngs, tuple(jnp.split(keys, pieces, axis=1))

        return jax.jit(fn)

    def _reset_shapes(self, keys):
        """The shared reset program's output shapes for reset keys [R, M, 2] (shapes): from
        the stored program where there is one (no MJX trace), else traced."""
        out = self.resets.out_shapes(keys)
        return jax.eval_shape(self.resets, keys) if out is None else out

    def chunk_pools(self, ts: TrainingState):
        """The reset-pool refreshes of a chunk starting from ``ts`` (batched), from the shared
        reset program: (next ``reset_rng`` [R, n, N, 2], states in pieces [R, 2N, ...])."""
        rngs, keys = self._pool_keys(ts.env_state.info["reset_rng"])
        return rngs, tuple(self.resets(k) for k in keys)

    def _pools_outside(self, ts: TrainingState) -> bool:
        """Whether a chunk takes its reset pools from ``chunk_pools`` (no MJX reset in the chunk
        program, which makes its trace and compile much cheaper): without a mesh, and while a
        chunk's pools take at most ``POOL_BYTES``."""
        pool = ts.env_state.info["reset_pool"]
        size = sum(x.size * x.dtype.itemsize for x in jax.tree.leaves(pool))
        return self.mesh is None and size * self.config.chunk_epochs <= POOL_BYTES

    @functools.cached_property
    def _init_env_keys(self):
        return jax.jit(jax.vmap(self.env_keys))

    @functools.cached_property
    def _eval_keys(self):
        """jit: key -> (the runs' eval keys [R, 2], their episodes' reset keys [R, E, 2])."""

        def fn(key):
            keys = jax.random.split(key, self.config.num_runs)
            episode = functools.partial(acting.episode_keys, num_envs=self.config.num_eval_envs)
            return keys, jax.vmap(episode)(keys)

        return jax.jit(fn)

    @functools.cached_property
    def init_runs(self):
        """(keys [R], ratios [R][, hparams {key: [R]}]) -> batched state, pre-trained when the
        method does (the demos enter as an argument, not a constant): the shared reset
        program (``initial_states``), then the init program (``init_runs.stored``; with a
        mesh, one program that resets too). Runs are initialised with ``lax.map``
        (sequentially): a vmapped orthogonal initialiser batches LAPACK QR, which deadlocks
        jaxlib 0.10's CPU runtime for >= 6 runs on 2 cores."""

        def fn(keys, ratios, hparams, demos, initial):
            state = jax.lax.map(lambda a: self.pretrain(self.init(*a), demos),
                                (keys, ratios, hparams, initial))  # fmt: skip
            return jax.tree.map(strong, state)  # as a restored state is: no weak types

        # BC pre-training runs thousands of SGD steps: compiled normally
        cheap = None if self.guidance.pretrains() else _cheap_compile()
        jitted = self._stored(*_jit_pair(fn, cheap, out_shardings=self._state_shardings(fn)),
                              "init")  # fmt: skip

        def init_runs(keys, ratios, hparams=None):
            hparams = self.run_hparams() if hparams is None else hparams
            initial = None if self.mesh is not None else self.initial_states(
                self._init_env_keys(keys))  # fmt: skip
            return jitted(keys, ratios, hparams, self.demos, initial)

        init_runs.stored = jitted
        return init_runs

    def abstract_state(self):
        """The batched state's shapes and dtypes (``jax.eval_shape`` of ``init_runs``): read from
        the stored reset and init programs when there are (no tracing), else traced."""
        keys, ratios = self.run_keys(), self.run_ratios()
        if self.mesh is None:
            env_keys = jax.eval_shape(self._init_env_keys, keys)  # nothing compiled here
            initial = self.resets.out_shapes(jax.eval_shape(self._initial_keys, env_keys))
            if initial is not None:
                out = self.init_runs.stored.out_shapes(keys, ratios, self.run_hparams(),
                                                       self.demos, initial)  # fmt: skip
                if out is not None:
                    return out
        return jax.eval_shape(self.init_runs, keys, ratios)

    def compile_ahead(self, ts=None, evaluate: bool = True) -> list:
        """Lowers the programs that a first chunk from states shaped as ``ts`` (default:
        ``abstract_state()``) runs, the chunk and (``evaluate``, ``num_eval_envs`` > 0) the eval
        program, and compiles each in its own thread, while this one goes on (initialising the
        runs): each program's call waits for its thread. The threads (none with a mesh)."""
        if self.mesh is not None:
            return []
        ts = self.abstract_state() if ts is None else ts
        threads = [self.chunk.compile_ahead(ts, self.demos)]
        if evaluate and self.config.num_eval_envs > 0:
            threads.append(self.evaluate.compile_ahead(ts))
        return [t for t in threads if t is not None]

    def init_runs_ahead(self, keys: jax.Array, ratios: jax.Array, hparams=None):
        """``init_runs(keys, ratios, hparams)``, and meanwhile the first chunk's programs: init
        runs in a thread while this one lowers them (``compile_ahead``, from the abstract
        state); their XLA compiles then run in threads of their own, beside init's, and their
        calls wait for them. The state, as ``init_runs`` gives it."""
        if self.mesh is not None:
            return self.init_runs(keys, ratios, hparams)
        import threading

        abstract = self.abstract_state()  # traces init here: the thread reuses the trace
        out = {}

        def init():
            try:
                out["state"] = jax.block_until_ready(self.init_runs(keys, ratios, hparams))
            except BaseException as e:  # noqa: BLE001 - raised in the caller's thread
                out["error"] = e

        thread = threading.Thread(target=init, name="init-runs", daemon=True)
        thread.start()
        try:
            ahead = self.compile_ahead(abstract)
        except Exception:  # noqa: BLE001 - then the calls compile (and raise) as usual
            ahead = []
        finally:
            thread.join()
        if "error" in out:
            for t in ahead:  # no compiling thread outlives a failed start
                t.join()
            raise out["error"]
        return out["state"]

    def train_runs(self):
        """Trains every run (seeds x ratios) to the end in one program: (state, metrics [R, E])."""
        state = self.init_runs(self.run_keys(), self.run_ratios())
        n = self.config.num_epochs
        fn = jax.jit(jax.vmap(lambda ts, d: self.run_epochs(ts, d, n), in_axes=(0, None)))
        return fn(state, self.demos)

    @functools.cached_property
    def chunk(self):
        """(batched state, demos) -> (state, metrics [R, chunk]): jit(vmap(scan(epoch))), its
        reset pools from the shared reset program (``chunk_pools``) when ``_pools_outside``,
        else refreshed inside. ``chunk.lower(state, demos)`` lowers the program it calls;
        ``chunk.args(state, demos)`` gives (that program, its arguments)."""
        n, r = self.config.chunk_epochs, self.config.num_runs

        def fn(ts, d):
            return self.run_epochs(ts, d, n)

        def fn_pools(ts, d, rngs, pieces):  # one run: pieces [2N, ...] -> pools [n, N, ...]
            b = self.config.ppo.num_envs
            states = jax.tree.map(
                lambda *x: jnp.concatenate(x)[: n * b].reshape((n, b) + x[0].shape[1:]), *pieces
            )
            return self.run_epochs(ts, d, n, (rngs, states))

        kw = dict(donate_argnums=0)
        if self.mesh is None:
            outside = self._with_env_options(over_runs(fn_pools, r, (0, None, 0, 0)),
                                             "chunk-pools", **kw)  # fmt: skip
        else:
            shard = self.state_shardings(self.abstract_state())
            rep = NamedSharding(self.mesh, PartitionSpec())
            kw.update(in_shardings=(shard, rep), out_shardings=(shard, rep))
            outside = None
        inside = self._with_env_options(over_runs(fn, r, (0, None)), "chunk", **kw)

        def args(ts, demos):
            if self._pools_outside(ts):  # False with a mesh (no outside program)
                return outside, (ts, demos, *self.chunk_pools(ts))
            return inside, (ts, demos)

        def chunk(ts, demos):
            program, a = args(ts, demos)
            return program(*a)

        def lower(ts, demos):
            program, a = args(ts, demos)
            return program.lower(*a)

        def compile_ahead(ts, demos):
            """Lowers the program that a chunk from states shaped as ``ts`` (arrays or their
            ``jax.ShapeDtypeStruct``s, not read after this returns) runs, and compiles it in a
            thread: the next such chunk call waits for it. The thread; None with a mesh or where
            there is nothing to compile."""
            if self.mesh is not None:
                return None
            shapes = jax.tree.map(_abstract, ts)
            if not self._pools_outside(shapes):
                return inside.compile_ahead(shapes, demos)
            rngs, keys = jax.eval_shape(self._pool_keys, shapes.env_state.info["reset_rng"])
            pieces = tuple(self._reset_shapes(k) for k in keys)
            return outside.compile_ahead(shapes, demos, rngs, pieces)

        chunk.lower, chunk.args, chunk.compile_ahead = lower, args, compile_ahead
        chunk._cache_size = lambda: sum(p._cache_size() for p in (inside, outside) if p)
        return chunk

    @functools.cached_property
    def evaluate(self):
        """(batched state, key) -> metrics [R]: the shared reset program, then the eval program
        (``evaluate.stored``: jit(vmap(eval)); with a mesh, one program that resets too)."""

        def fn(ts, keys, initial):
            one = over_runs(self.evaluate_one, self.config.num_runs)
            return one(ts.policy_params, ts.normalizer, keys, initial)

        jitted = self._with_env_options(fn, "evaluate", eval_envs=True)

        def args(ts, key):
            keys, episode_keys = self._eval_keys(key)
            initial = None if self.mesh is not None else self.initial_states(episode_keys)
            return ts, keys, initial

        def evaluate(ts, key):
            return jitted(*args(ts, key))

        started = {}  # the threads of compile_ahead, by the states' shapes

        def compile_ahead(ts):
            """Lowers the eval program for states shaped as ``ts`` (arrays or their
            ``jax.ShapeDtypeStruct``s, not read after this returns) and compiles it in a
            thread: the next ``evaluate`` of such a state waits for it, then runs at once
            (``Stored.compile_ahead``). The thread (the one started for these shapes before, if
            any); None with a mesh or where there is nothing to compile."""
            if self.mesh is not None:
                return None
            shapes = jax.tree.map(_abstract, ts)
            sig = executables._signature(shapes)
            if sig not in started:
                keys, episode_keys = jax.eval_shape(self._eval_keys, jax.random.PRNGKey(0))
                initial = self._reset_shapes(jax.eval_shape(self._initial_keys, episode_keys))
                started[sig] = jitted.compile_ahead(shapes, keys, initial)
            return started[sig]

        evaluate.stored = jitted
        evaluate.lower = lambda ts, key: jitted.lower(*args(ts, key))
        evaluate.compile_ahead = compile_ahead
        return evaluate

    def _with_env_options(self, fn, name: str, eval_envs=False, **jit_kw) -> executables.Stored:
        """``_stored(jit(fn))`` compiled with the env's ``compiler_options`` for the envs it
        steps side by side (nested calls go to a plain jit: compile options are top-level
        only)."""
        c = self.config
        width = c.num_runs * (c.num_eval_envs if eval_envs else c.ppo.num_envs)
        jitted, nested = _jit_pair(fn, compiler_options(self.env, width), **jit_kw)
        return self._stored(jitted, nested, name, eval_envs=eval_envs)

    def _stored(self, jitted, nested, name: str, eval_envs=False) -> executables.Stored:
        """``jitted`` with its executables kept on disk (``executables``), keyed by the config
        (less what its program does not read: total_steps, and num_eval_envs outside eval) and
        the env's wrapper classes."""
        cfg = dataclasses.replace(self.config, total_steps=0)
        if not eval_envs:
            cfg = dataclasses.replace(cfg, num_eval_envs=0)
        env, kinds = self.env, []
        while env is not None and len(kinds) < 16:
            kinds.append(f"{type(env).__module__}.{type(env).__qualname__}")
            env = getattr(env, "env", None)
        return executables.Stored(jitted, name, repr((cfg, kinds)), nested)

    def _state_shardings(self, fn):
        if self.mesh is None:
            return None
        abstract = jax.eval_shape(fn, self.run_keys(), self.run_ratios(), self.run_hparams(),
                                  self.demos, None)  # fmt: skip
        return self.state_shardings(abstract)

    def state_shardings(self, abstract_state: TrainingState):
        """Env-state leaves [R, B, ...] sharded on B over the mesh; everything else replicated."""
        rep = NamedSharding(self.mesh, PartitionSpec())
        env = NamedSharding(self.mesh, PartitionSpec(None, "data"))
        shard = jax.tree.map(lambda _: rep, abstract_state)
        return shard.replace(env_state=jax.tree.map(lambda _: env, abstract_state.env_state))
