"""``SlidingBridgeVectorEnv``: N bridges stepped in one Rust call, in parallel over all cores.

It is the ``vector_entry_point`` of ``isobridge/SlidingBridge-v1``, so
``gymnasium.make_vec("isobridge/SlidingBridge-v1", num_envs=N)`` builds it. Each row is drawn exactly
as the single env draws its episodes (one :class:`~isobridge.env.SlidingBridgeEnv` per row holds its
seeded generator and configuration), and is stepped by the same Rust code. So after
``reset(seed=s)`` row ``i`` is bit-identical to ``gym.make(...).reset(seed=s + i)`` under the same
actions, whatever N or the number of threads (``RAYON_NUM_THREADS``).
"""

from __future__ import annotations

import copy
import json
from typing import Any, Sequence

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

import isobridge._core as _core

from .env import DRAW_KEYS, INFO_SIGNALS, SlidingBridgeEnv
from .simulate import summarize

SIGNAL_KEYS = tuple(INFO_SIGNALS.values())  # the columns of Batch.signals, as info keys
#: The most rows one vector env may have.
MAX_NUM_ENVS = 1_000_000


def _check_max_episode_steps(value: Any) -> None:
    if value is not None and (isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1):
        raise ValueError(f"max_episode_steps must be a whole number >= 1 or None, got {value!r}")


class SlidingBridgeVectorEnv(VectorEnv):
    """``num_envs`` copies of ``SlidingBridge-v1`` stepped together in Rust.

    Arguments are those of :class:`~isobridge.env.SlidingBridgeEnv`, plus ``num_envs`` and
    ``autoreset_mode`` (``NEXT_STEP``, the default, ``SAME_STEP`` or ``DISABLED``, as in gymnasium).
    ``info`` is a dict of arrays: the physical signals of every row (SI; views of one fresh array per
    step), the row's episode draw (``env.DRAW_KEYS``: ``record``, ``pga_g``, ``fmax``, ``df``, ``delay_s``, ...; the same array
    objects from one reset to the next, so treat them as read-only), ``diverged`` and ``stroke_exceeded``, and
    for rows whose episode just ended ``episode_metrics`` with its mask ``_episode_metrics``. With
    ``SAME_STEP`` also ``final_obs`` and ``final_info`` with their masks, as gymnasium's vector envs do.
    ``render_mode="rgb_array"`` renders row 0 (the frame the single env draws; only that row keeps
    its time histories). ``max_episode_steps`` truncates every row's episode at that many steps, as
    ``gymnasium.make``'s time limit does (``gymnasium.make_vec`` passes it here).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"], "render_fps": SlidingBridgeEnv.metadata["render_fps"]}

    def __init__(self, num_envs: int = 1, autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                 render_mode: str | None = None, max_episode_steps: int | None = None, **env_kwargs: Any):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a whole number >= 1, got {num_envs!r}")
        if num_envs > MAX_NUM_ENVS:
            raise ValueError(f"num_envs = {num_envs}: at most {MAX_NUM_ENVS:,} rows (each holds about 7 KiB in Rust and a Python "
                             "row object; 100,000 rows took 685 MB and a 27 s reset)")
        _check_max_episode_steps(max_episode_steps)
        try:
            self.autoreset_mode = autoreset_mode if isinstance(autoreset_mode, AutoresetMode) else AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(f"autoreset_mode must be one of {[m.value for m in AutoresetMode]}, got {autoreset_mode!r}") from None
        self.metadata = dict(self.metadata, autoreset_mode=self.autoreset_mode)
        # Rendering draws the first row, as gymnasium's vector envs do.
        template = SlidingBridgeEnv(render_mode=render_mode, **env_kwargs)
        self.render_mode = render_mode
        self._spec0: Any = None  # row 0's episode, for render()
        # Rows share the (read-only) motions and configuration; each gets its own generator at reset.
        self.envs = [template] + [copy.copy(template) for _ in range(num_envs - 1)]
        if render_mode is not None:  # only the rendered row keeps its time histories
            quiet = json.loads(template._config_json)
            quiet["record_history"] = False
            for e in self.envs[1:]:
                e._config_json = json.dumps(quiet)
        self.num_envs = int(num_envs)
        self.single_observation_space = template.observation_space
        self.single_action_space = template.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        n, d = self.num_envs, self.single_observation_space.shape[0]
        self._batch = _core.Batch(n, d)
        self.max_episode_steps = max_episode_steps  # kept by the batch, which truncates rows there
        self._obs = np.zeros((n, d), dtype=np.float32)
        self._rewards = np.zeros(n)
        # One (4, n) array for the flags, rows: terminated, truncated, diverged, stroke_exceeded.
        self._flags = np.zeros((4, n), dtype=bool)
        self._terminated, self._truncated, self._diverged, self._stroke = self._flags
        self._skip = np.zeros(n, dtype=bool)
        # A boolean row mask's bytes compared with this is a test for any True entry without a NumPy
        # reduction (1.3-4 us each at 16 envs, measured; see _any).
        self._none_true = bytes(n)
        self._signals = np.zeros((n, _core.N_SIGNALS))
        self._autoreset = np.zeros(n, dtype=bool)
        self._any_autoreset = False  # self._autoreset.any(), kept alongside it
        self._skip_dirty = False  # self._skip may hold True entries from the last step
        self._draw = {k: np.empty(n, dtype=object) if k == "record" else np.zeros(n) for k in DRAW_KEYS}
        self._draw_copy: dict[str, np.ndarray] | None = None  # handed out until the next reset
        self._ready = False

    @property
    def max_episode_steps(self) -> int | None:
        """Every row's episode is truncated after this many steps (None: at the record's end only),
        counted by the batch from each row's reset; settable, taking effect at the next step."""
        return self._batch.max_steps

    @max_episode_steps.setter
    def max_episode_steps(self, value: int | None) -> None:
        _check_max_episode_steps(value)
        self._batch.max_steps = None if value is None else int(value)

    # -- resets ---------------------------------------------------------------------------------
    def _reset_row(self, i: int, options: dict[str, Any] | None = None) -> None:
        env = self.envs[i]
        spec = env.draw_episode(options)
        self._batch.set(i, *env.episode_args(spec))
        if i == 0:
            self._spec0 = spec
        for k, v in env.episode_info(spec).items():
            self._draw[k][i] = v
        self._draw_copy = None

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        n = self.num_envs
        if seed is None or isinstance(seed, (int, np.integer)):
            seeds = [None if seed is None else int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"reset: got {len(seeds)} seeds for {n} environments")
        opts = dict(options or {})
        mask = np.asarray(opts.pop("reset_mask", np.ones(n, dtype=bool)), dtype=bool)
        if mask.shape != (n,):
            raise ValueError(f"reset: reset_mask must have shape ({n},), got {mask.shape}")
        rows = [int(i) for i in np.flatnonzero(mask)]
        return self.reset_rows(rows, [seeds[i] for i in rows], [opts] * len(rows))

    def reset_rows(self, rows: Sequence[int], seeds: Sequence[int | None], options: Sequence[dict[str, Any] | None]) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the given rows, each with its own seed (None: continue its generator) and options."""
        if not self._ready and sorted(rows) != list(range(self.num_envs)):
            raise ValueError("reset: the first reset must reset every environment")
        for i, s, o in zip(rows, seeds, options):
            if s is not None:
                self.envs[i].reset_rng(int(s))
            self._reset_row(i, o)
            self._autoreset[i] = False
        self._any_autoreset = bool(self._autoreset.any())
        self._ready = True
        self._batch.observe(self._obs)
        self._batch.signals(self._signals)
        return self._obs.copy(), self._info()

    # -- stepping -------------------------------------------------------------------------------
    def _any(self, mask: np.ndarray) -> bool:
        """Whether a boolean row mask has a True entry (its bytes against all-False: no reduction)."""
        return mask.tobytes() != self._none_true

    def _step_core(self, actions: np.ndarray) -> None:
        """Check the actions, do NEXT_STEP resets, step the batch into the internal buffers."""
        if not self._ready:
            raise RuntimeError("call reset() before step()")
        a = self._batch.check_actions(actions)  # one float64 per row, each finite, or refused naming the row
        pending = self._any_autoreset
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            if pending:
                np.copyto(self._skip, self._autoreset)
                for i in np.flatnonzero(self._autoreset):
                    self._reset_row(int(i))
            elif self._skip_dirty:
                self._skip[:] = False
            self._skip_dirty = pending
        elif pending and self.autoreset_mode == AutoresetMode.DISABLED:
            i = int(np.flatnonzero(self._autoreset)[0])
            raise RuntimeError(f"environment {i} ended and autoreset is DISABLED: reset it (options={{'reset_mask': ...}})")
        self._batch.step(a, self._skip, self._obs, self._rewards, self._flags, self._signals)

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        self._step_core(actions)
        ended = self._terminated | self._truncated
        any_ended = self._any(ended)
        info = self._info()
        if any_ended:
            info.update(self._ended_info(ended))
        self._any_autoreset = any_ended
        if self.autoreset_mode == AutoresetMode.SAME_STEP and any_ended:
            info["final_obs"] = np.where(ended[:, None], self._obs, 0.0).astype(np.float32)
            info["_final_obs"] = ended.copy()
            info["final_info"] = {k: v.copy() for k, v in info.items() if not k.startswith("final") and not k.startswith("_final")}
            info["_final_info"] = ended.copy()
            self._reset_ended(ended)
            info.update(self._info(signals_only=True))
            self._autoreset[:] = False
            self._any_autoreset = False
        else:
            self._autoreset = ended
        return self._obs.copy(), self._rewards.copy(), self._terminated.copy(), self._truncated.copy(), info

    def _info(self, signals_only: bool = False) -> dict[str, Any]:
        sig = self._signals.copy()  # one copy; the entries are views of its columns
        info: dict[str, Any] = {k: sig[:, j] for j, k in enumerate(SIGNAL_KEYS)}
        if self._draw_copy is None:
            self._draw_copy = {k: v.copy() for k, v in self._draw.items()}
        info.update(self._draw_copy)
        if not signals_only:
            info["diverged"] = self._diverged.copy()
            info["stroke_exceeded"] = self._stroke.copy()
        return info

    def _reset_ended(self, ended: np.ndarray) -> None:
        """SAME_STEP autoreset: start new episodes in the rows that ended and observe them."""
        for i in np.flatnonzero(ended):
            self._reset_row(int(i))
        self._batch.observe(self._obs)
        self._batch.signals(self._signals)

    def render(self) -> np.ndarray | None:
        """With ``render_mode="rgb_array"``: row 0's frame, as :meth:`SlidingBridgeEnv.render` draws it."""
        if self.render_mode != "rgb_array":
            return None
        from .env import render_frame

        return render_frame(self._spec0, self._batch.history(0) if self._ready else None, self.envs[0].base_params)

    def episode_metrics(self, i: int) -> dict[str, Any]:
        """The metrics of row ``i``'s episode so far (as ``isobridge.simulate`` reports them)."""
        return summarize(json.loads(self._batch.metrics_json(int(i))))

    def step_sb3(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[int, tuple[np.ndarray, dict[str, Any], bool]]]:
        """SAME_STEP stepping as stable-baselines3 wants it, checked and stepped in one Rust call on
        the batch's own buffers, without the info arrays: returns fresh (obs float32, rewards
        float32, dones) and, per ended row, (final obs, episode metrics, truncated and not
        terminated: SB3's ``TimeLimit.truncated``, true at the record's end or at
        ``max_episode_steps``); ended rows are already reset and ``obs`` holds their first
        observation. The buffers :meth:`step` fills (and its info's signals) are not updated."""
        if self.autoreset_mode != AutoresetMode.SAME_STEP:
            raise RuntimeError("step_sb3 needs autoreset_mode SAME_STEP")
        if not self._ready:
            raise RuntimeError("call reset() before step()")
        obs, rewards, dones, ended = self._batch.step_sb3(actions)
        finals: dict[int, tuple[np.ndarray, dict[str, Any], bool]] = {}
        if ended:
            finals = {i: (obs[i].copy(), self.episode_metrics(i), time_limit) for i, time_limit in ended}
            for i in finals:
                self._reset_row(i)
            self._batch.observe(obs)  # the new episodes' first observations (the other rows' are unchanged)
        return obs, rewards, dones, finals

    def _ended_info(self, ended: np.ndarray) -> dict[str, Any]:
        rows = {int(i): self.episode_metrics(int(i)) for i in np.flatnonzero(ended)}
        keys = next(iter(rows.values())).keys()
        out: dict[str, np.ndarray] = {}
        for k in keys:
            if k == "params":
                continue
            sample = next(iter(rows.values()))[k]
            arr = np.zeros(self.num_envs, dtype=bool if isinstance(sample, bool) else (np.int64 if isinstance(sample, int) else float))
            for i, r in rows.items():
                arr[i] = r[k]
            out[k] = arr
        return {"episode_metrics": out, "_episode_metrics": ended.copy()}

    # -- introspection (used by the SB3 wrapper) -------------------------------------------------
    def get_attr(self, name: str) -> tuple[Any, ...]:
        return tuple(getattr(env, name) for env in self.envs)

    def set_attr(self, name: str, values: Any | Sequence[Any]) -> None:
        if not isinstance(values, (list, tuple)):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(f"set_attr: {len(values)} values for {self.num_envs} environments")
        for env, v in zip(self.envs, values):
            setattr(env, name, v)

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        out = []
        for env in self.envs:
            f = getattr(env, name)
            out.append(f(*args, **kwargs) if callable(f) else f)
        return tuple(out)
