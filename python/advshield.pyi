"""Type stubs of the advshield module (python/advshield_module.cc; docs/python.md).

Every public name of the module is declared here, and the test
`test_the_stubs_declare_the_module` checks that both agree.
"""
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


class InputError(ValueError):
    """Bad input (an unknown env, a setting that does not exist, an array of the wrong shape):
    the message names the value and the fix."""


class SimState:
    """An exact snapshot of a simulator (Env.save); Env.restore replays bit for bit."""


class Env:
    """One simulator instance: a registered env or a system file (make_env)."""

    name: str
    description: str
    obs_dim: int
    state_dim: int
    action_dim: int
    horizon: int
    """Steps per trajectory."""
    obs_names: List[str]
    state_names: List[str]
    action_names: List[str]
    action_low: FloatArray
    action_high: FloatArray
    variables: List[str]
    """The names a spec may use."""
    default_spec: str
    default_filter: List[str]
    """The attack dims by default."""
    state: FloatArray
    """The state vector (state_names); setting it moves the simulator there."""

    def reset(self, seed: int) -> FloatArray:
        """Draws an initial state from the env's stream `seed`; returns the observation."""
    def observe(self) -> FloatArray:
        """The observation of the current state (obs_dim values)."""
    def step(self, action: FloatArray) -> Tuple[FloatArray, float, bool, bool]:
        """Applies one action; returns (obs, reward, terminated, diverged)."""
    def save(self) -> SimState:
        """An exact snapshot; restore() replays bit for bit."""
    def restore(self, snapshot: SimState) -> None: ...
    def values(self) -> Dict[str, float]:
        """The spec variables' current values, by name."""
    def linear_model(self) -> Dict[str, FloatArray]:
        """Linear envs: the one-step model x+ = A x + B u + c (keys A, B, c) and the cost
        weights (q_diag, r_diag)."""


class Spec:
    """A safety spec over an env's variables (make_spec)."""

    text: str

    def robustness(self, env: Env) -> float:
        """L(phi) of the env's current state: > 0 safe, <= 0 a violation."""


class Policy:
    """A controller: a builtin, a policy file, or a Python callable."""

    obs_dim: int
    action_dim: int

    def act(self, obs: FloatArray, seed: int = 0) -> FloatArray:
        """The action for one observation (`seed` drives a stochastic policy's draw)."""
    def describe(self) -> str: ...


class Detector:
    """An adversarial-state detector (docs/detector.md): margin(obs) <= C fires the shield."""

    def margin(self, obs: FloatArray) -> float:
        """The margin of one observation, in [-1, 1] (low: adversarial)."""
    def fires(self, obs: FloatArray, c: float = 0.0) -> bool:
        """True if the shield hands over at threshold C."""


def make_env(name: str, options: Dict[str, str] = {}) -> Env:
    """An env of `advshield envs` with its options, or a system file (*.yaml,
    docs/linear-systems.md)."""
def make_spec(env: Env, text: str = "", delta: float = 1.0, semantics: str = "paper") -> Spec:
    """The env's default spec, a named spec of it, or spec text (docs/spec-language.md)."""
def load_policy(policy: str, env: Env) -> Policy:
    """A builtin of the env ('lqr', '0.5*lqr'), 'zero', 'random', or a .policy / .pt file."""
def callable_policy(fn: Callable[[FloatArray], FloatArray], env: Env, name: str = "python callable",
                    batched: bool = False) -> Policy:
    """A controller computed in Python: fn(obs) -> action on 1-D arrays, or with batched=True
    fn(obs_batch) -> actions on (k, obs_dim) and (k, action_dim) arrays, called once per step
    for blocks of 64 episodes per thread in rollouts and the random attack."""
def rollouts(env: Env, policy: Policy, episodes: int = 1, seed: int = 0, steps: int = -1,
             stop_at_violation: bool = False, threads: int = 1, spec: Optional[Spec] = None) -> Dict[str, Any]:
    """Per-episode arrays: return, min_robustness, safe, diverged, steps, first_violation,
    final_state; as `advshield rollout`, independent of the thread count."""
def attack(env: Env, policy: Policy, method: str = "random", eps: float = 0.0, eps_from_initial_set: bool = False,
           samples: int = 40000, stride: int = 1, seed: int = 0, threads: int = 1, out: str = "",
           bo: Dict[str, Any] = {}, filter: List[str] = [], nominal_draws: int = 100,
           spec: Optional[Spec] = None) -> Dict[str, Any]:
    """A random, bo (GP-EI), turbo or hesbo attack, as `advshield attack`; counts and per-evaluation
    arrays (k, robustness, is_unsafe); with `out` the attack set file attack_METHOD.h5."""
def run(config: str, out: str, threads: int = -1, force: bool = False,
        stop_after: str = "") -> Optional[Dict[str, Any]]:
    """Runs (or resumes) the pipeline of a config file, as `advshield run`; metrics.json as a
    dict (None when stopped before the report)."""
def ceiling(env: Env, policy: Policy, attack: str, method: str = "auto", max_states: int = 0, seed: int = 0,
            threads: int = 1, out: str = "", fallback: Optional[Policy] = None,
            options: Dict[str, Any] = {}) -> Dict[str, Any]:
    """The recoverability ceiling of an attack set file, as `advshield ceiling`: ceiling.json's
    numbers and per-state arrays (eval_index, k, label, margin); with `out` the files."""
def load_detector(path: str, env: Env) -> Detector:
    """A detector file (a run's detector.det, or `advshield detector train`)."""
def make_mpc(env: Env, victim: Policy, spec: Optional[Spec] = None, options: Dict[str, Any] = {}) -> Policy:
    """The MPC fallback: linear (an LP per step) on a linear env with an affine spec, else the
    sampling MPC correcting `victim`; `options` are the aux.mpc_NAME settings without the prefix."""
def make_shield(victim: Policy, fallback: Policy, detector: Detector, c: float = 0.0) -> Policy:
    """The shield as a Policy: the fallback acts where detector.fires(obs, c), the victim
    elsewhere."""
def evaluate(env: Env, shield: Policy, attack: str, episodes: int = 1000, c_sweep: int = 10,
             c_sweep_episodes: int = 1000, seed: int = 0, threads: int = 0, out: str = "") -> Dict[str, Any]:
    """The shield's evaluation against a BO attack set (defense success, paired performance,
    C sweep), as `advshield evaluate` writes it (evaluation.json)."""
