"""The Python module against the command line: the same seed gives the same numbers.

Run by CTest (Python.ModuleMatchesTheCommandLine) with PYTHONPATH at the build's python/
folder, ADVSHIELD_CLI the advshield program and ADVSHIELD_SOURCE_DIR the source tree.
"""
import json
import os
import re
import subprocess
import sys

import h5py
import numpy as np
import pytest

import advshield

CLI = os.environ["ADVSHIELD_CLI"]
SOURCE = os.environ["ADVSHIELD_SOURCE_DIR"]
VOLATILE = {"wall_seconds", "cpu_seconds", "training_seconds", "seconds", "started", "finished",
            "wall_seconds_last_invocation", "config_hash"}  # the hash covers the effective config, threads included


def cli(*args):
    return subprocess.run([CLI, *args], check=True, capture_output=True, text=True).stdout


def stripped(x):
    if isinstance(x, dict):
        return {k: stripped(v) for k, v in x.items() if k not in VOLATILE}
    if isinstance(x, list):
        return [stripped(v) for v in x]
    return x


def h5_contents(path):
    """Every dataset's values and every attribute but the timings, by name."""
    out = {}
    with h5py.File(path) as f:
        def visit(name, obj):
            for k, v in obj.attrs.items():
                if k not in VOLATILE:
                    out[f"{name}@{k}"] = np.asarray(v).tolist()
            if isinstance(obj, h5py.Dataset):
                out[name] = np.asarray(obj[()]).tolist()
        for k, v in f.attrs.items():
            if k not in VOLATILE:
                out[f"@{k}"] = np.asarray(v).tolist()
        f.visititems(visit)
    return out


def test_rollouts_equal_the_cli_at_any_thread_count():
    # The random policy: each episode's draws come from its own stream, at any thread count.
    env = advshield.make_env("pendulum")
    policy = advshield.load_policy("random", env)
    r1 = advshield.rollouts(env, policy, episodes=24, seed=3, threads=1)
    r2 = advshield.rollouts(env, policy, episodes=24, seed=3, threads=2)
    for k in r1:
        np.testing.assert_array_equal(r1[k], r2[k])
    j = json.loads(cli("rollout", "--env", "pendulum", "--policy", "random", "--episodes", "24", "--seed", "3",
                       "--json", "--quiet"))
    assert [e["return"] for e in j["episodes"]] == r1["return"].tolist()
    assert [e["min_robustness"] for e in j["episodes"]] == r1["min_robustness"].tolist()
    assert [e["safe"] for e in j["episodes"]] == r1["safe"].tolist()
    assert [e["final_state"] for e in j["episodes"]] == r1["final_state"].tolist()
    assert len(set(r1["return"].tolist())) == 24, "every episode its own start and draws"


def test_bo_attack_writes_the_cli_attack_set(tmp_path):
    env = advshield.make_env("pendulum")
    policy = advshield.load_policy("0.35*lqr", env)
    mine = tmp_path / "module"
    theirs = tmp_path / "cli"
    r = advshield.attack(env, policy, method="bo", eps=0.08, stride=25, seed=1, threads=2, out=str(mine),
                         bo={"calls": 12, "initial": 5})
    cli("attack", "--env", "pendulum", "--policy", "0.35*lqr", "--method", "bo", "--eps", "0.08", "--stride", "25",
        "--calls", "12", "--initial", "5", "--seed", "1", "--threads", "1", "--out", str(theirs), "--quiet")
    assert h5_contents(mine / "attack_bo.h5") == h5_contents(theirs / "attack_bo.h5")
    assert r["evaluations"] == 12 * 8  # 200 nominal states, every 25th
    assert r["unsafe"] == int(r["is_unsafe"].sum()) > 0
    np.testing.assert_array_equal(r["is_unsafe"], r["robustness"] <= 0)


def test_env_steps_and_snapshots_replay_exactly():
    env = advshield.make_env("hopper")
    assert (env.obs_dim, env.action_dim) == (11, 3)
    env.reset(7)
    snap = env.save()
    a = np.array([0.3, -0.2, 0.1])
    first = [env.step(a) for _ in range(20)]
    env.restore(snap)
    again = [env.step(a) for _ in range(20)]
    for (o1, r1, t1, d1), (o2, r2, t2, d2) in zip(first, again):
        np.testing.assert_array_equal(o1, o2)
        assert (r1, t1, d1) == (r2, t2, d2)
    spec = advshield.make_spec(env)
    assert spec.text == env.default_spec
    assert spec.robustness(env) > 0
    state = env.state
    env.state = state
    np.testing.assert_array_equal(env.state, state)
    with pytest.raises(ValueError, match="action must be a 1-D array of 3 values"):
        env.step(np.zeros(2))


def test_a_system_file_is_an_env_equal_to_the_builtin():
    path = os.path.join(SOURCE, "examples", "linear", "car-platoon-4.yaml")
    mine, builtin = advshield.make_env(path), advshield.make_env("car-platoon-4")
    a = advshield.rollouts(mine, advshield.load_policy("lqr", mine), episodes=5, seed=3)
    b = advshield.rollouts(builtin, advshield.load_policy("lqr", builtin), episodes=5, seed=3)
    for key in ("return", "min_robustness", "steps"):
        np.testing.assert_array_equal(a[key], b[key])
    model = advshield.make_env(os.path.join(SOURCE, "examples", "linear", "heated-room.yaml")).linear_model()
    np.testing.assert_array_equal(model["c"], [0.05, 0.025])  # continuous time, dt = 1 minute
    with pytest.raises(ValueError, match="do not apply to the system file"):
        advshield.make_env(path, {"clip": "each"})


def test_bad_input_is_a_value_error_naming_it():
    env = advshield.make_env("pendulum")
    policy = advshield.load_policy("lqr", env)
    with pytest.raises(ValueError, match="callz"):
        advshield.attack(env, policy, method="bo", eps=0.1, bo={"callz": 3})
    with pytest.raises(ValueError, match="nosuchenv"):
        advshield.make_env("nosuchenv")
    with pytest.raises(ValueError, match="exactly one of eps"):
        advshield.attack(env, policy)


@pytest.mark.skipif(not hasattr(advshield, "run"), reason="built without libtorch")
def test_pipeline_gives_the_cli_metrics(tmp_path):
    config = os.path.join(SOURCE, "configs", "pendulum-weak-lqr-quick.yaml")
    m = advshield.run(config, str(tmp_path / "module"), threads=1)
    cli("run", config, "--out", str(tmp_path / "cli"), "--threads", "2")
    with open(tmp_path / "cli" / "metrics.json") as f:
        assert stripped(m) == stripped(json.load(f))
    assert m["defense"]["total"] > 0

    # The ceiling of the run's BO attack, recomputed from Python: the same exact labels.
    run = tmp_path / "module"
    env = advshield.make_env("pendulum")
    victim = advshield.load_policy("0.35*lqr", env)
    c = advshield.ceiling(env, victim, str(run / "attack_bo.h5"), threads=2, out=str(tmp_path / "ceiling"))
    with h5py.File(run / "ceiling.h5", "r") as f:
        np.testing.assert_array_equal(c["eval_index"], f["eval_index"][()])
        names = {0: "unrecoverable", 1: "recoverable", 2: "unknown"}
        assert c["label"] == [names[int(l)] for l in f["label"][()]]
    assert c["method"] == "lp" and c["recoverable"] == m["ceiling"]["recoverable"]
    assert (tmp_path / "ceiling" / "ceiling.h5").exists()
    with pytest.raises(ValueError, match="was made on env 'pendulum'"):
        car = advshield.make_env("car-platoon-4")
        advshield.ceiling(car, advshield.load_policy("lqr", car), str(run / "attack_bo.h5"))

    # The run's shield from Python: a threshold below every margin never hands over (the
    # victim's episodes), one above every margin always does (the fallback's).
    detector = advshield.load_detector(str(run / "detector.det"), env)
    fallback = advshield.load_policy(str(run / "aux.policy"), env)
    obs = env.reset(3)
    assert -1.0 <= detector.margin(obs) <= 1.0
    assert detector.fires(obs, 2.0) and not detector.fires(obs, -2.0)
    for c_value, alone in ((-2.0, victim), (2.0, fallback)):
        shield = advshield.make_shield(victim, fallback, detector, c_value)
        a = advshield.rollouts(env, shield, episodes=8, seed=4)
        b = advshield.rollouts(env, alone, episodes=8, seed=4)
        np.testing.assert_array_equal(a["return"], b["return"])

    # The shield's evaluation from Python is the CLI's, number for number.
    shield = advshield.make_shield(victim, fallback, detector, 0.0)
    budget = dict(episodes=100, c_sweep=3, c_sweep_episodes=50, seed=2)
    e = advshield.evaluate(env, shield, str(run / "attack_bo.h5"), threads=2, **budget)
    cli("evaluate", "--env", "pendulum", "--policy", "0.35*lqr", "--aux", str(run / "aux.policy"), "--detector",
        str(run / "detector.det"), "--attack", str(run / "attack_bo.h5"), "--episodes", "100", "--c-sweep", "3",
        "--c-sweep-episodes", "50", "--seed", "2", "--threads", "1", "--out", str(tmp_path / "evaluation"))
    with open(tmp_path / "evaluation" / "evaluation.json") as f:
        assert e == json.load(f)
    assert e["defense"]["total"] == m["defense"]["total"] and len(e["c_sweep"]) == 3
    # Around a batched callable victim the evaluation steps its episodes together, the victim
    # called once per step for all those the detector leaves to it: the same evaluation.
    calls = []
    def batch(obs):
        calls.append(len(obs))
        return np.stack([victim.act(o) for o in obs])
    py_victim = advshield.callable_policy(batch, env, batched=True)
    py_shield = advshield.make_shield(py_victim, fallback, detector, 0.0)
    assert advshield.evaluate(env, py_shield, str(run / "attack_bo.h5"), threads=2, **budget) == e
    assert max(calls) > 32
    with pytest.raises(ValueError, match="needs a shield"):
        advshield.evaluate(env, victim, str(run / "attack_bo.h5"))


def test_a_python_callable_is_a_victim():
    env = advshield.make_env("pendulum")
    lqr = advshield.load_policy("lqr", env)
    wrapped = advshield.callable_policy(lambda obs: lqr.act(obs), env)
    kw = dict(method="random", eps=0.5, samples=300, seed=5)  # 11 of 300 unsafe
    builtin = advshield.attack(env, lqr, threads=1, **kw)
    called = advshield.attack(env, wrapped, threads=2, **kw)
    for k in ("k", "robustness", "is_unsafe"):
        np.testing.assert_array_equal(builtin[k], called[k])
    assert 0 < builtin["unsafe"] < 300

    # The LQR computed in Python from the env's model (scipy's DARE), saturated at the bounds.
    from scipy.linalg import solve_discrete_are
    m = env.linear_model()
    A, B, Q, R = m["A"], m["B"], np.diag(m["q_diag"]), np.diag(m["r_diag"])
    P = solve_discrete_are(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    mine = advshield.callable_policy(lambda x: np.clip(-K @ x, env.action_low, env.action_high), env, "scipy lqr")
    ours = advshield.attack(env, mine, threads=2, **kw)
    np.testing.assert_array_equal(ours["k"], builtin["k"])
    np.testing.assert_allclose(ours["robustness"], builtin["robustness"], rtol=1e-7, atol=1e-9)
    clear = np.abs(builtin["robustness"]) > 1e-6
    np.testing.assert_array_equal(ours["is_unsafe"][clear], builtin["is_unsafe"][clear])

    # Batched: one call per step for a block of 64 episodes, the same attack set.
    calls = []
    def batch(obs):
        calls.append(len(obs))
        return np.stack([lqr.act(o) for o in obs])
    batched = advshield.callable_policy(batch, env, batched=True)
    in_blocks = advshield.attack(env, batched, threads=2, **kw)
    for k in ("k", "robustness", "is_unsafe"):
        np.testing.assert_array_equal(builtin[k], in_blocks[k])
    assert max(calls) > 32 and len(calls) < sum(calls) / 10  # unsafe rollouts are replayed one by one
    # The BO attack with a batched callable searches its attacked states together: one call
    # per step for all of them, and the same attack set as the native policy's.
    bo_kw = dict(method="bo", eps=0.5, stride=20, seed=5, bo={"calls": 12, "initial": 5})
    native_bo = advshield.attack(env, lqr, threads=1, **bo_kw)
    calls.clear()
    batched_bo = advshield.attack(env, batched, threads=2, **bo_kw)
    for k in ("k", "robustness", "is_unsafe"):
        np.testing.assert_array_equal(native_bo[k], batched_bo[k])
    searches = len(set(native_bo["k"].tolist()))
    assert searches > 1 and 1 < max(calls) <= searches  # the searches of the block in one call
    r1 = advshield.rollouts(env, lqr, episodes=100, seed=2)
    r2 = advshield.rollouts(env, batched, episodes=100, seed=2, threads=2)
    for key in ("return", "min_robustness", "steps"):
        np.testing.assert_array_equal(r1[key], r2[key])
    with pytest.raises(ValueError, match=r"must return an array of shape \(\d+, 1\)"):
        advshield.rollouts(env, advshield.callable_policy(lambda o: o, env, batched=True), episodes=2)

    def broken(obs):
        raise RuntimeError("no action today")
    with pytest.raises(ValueError, match="no action today"):
        advshield.rollouts(env, advshield.callable_policy(broken, env), episodes=2)


def test_the_ceiling_batches_a_batched_victim(tmp_path):
    """The ceiling's sampling search steps the candidates of an iteration together with a
    batched callable victim: one call per step for all of them, the same labels and margins."""
    env = advshield.make_env("pendulum")
    weak = advshield.load_policy("0.3*lqr", env)
    advshield.attack(env, weak, method="bo", eps=0.5, stride=20, seed=5, bo={"calls": 12, "initial": 5},
                     out=str(tmp_path))
    calls = []
    def batch(obs):
        calls.append(len(obs))
        return np.stack([weak.act(o) for o in obs])
    batched = advshield.callable_policy(batch, env, batched=True)
    kw = dict(method="sampling", threads=2, options={"samples": 8, "iterations": 2, "elites": 2})
    attack = str(tmp_path / "attack_bo.h5")
    native = advshield.ceiling(env, weak, attack, **kw)
    ours = advshield.ceiling(env, batched, attack, **kw)
    assert native["tested"] > 1 and 0 < native["recoverable"]
    for k in ("eval_index", "k", "margin"):
        np.testing.assert_array_equal(native[k], ours[k])
    assert native["label"] == ours["label"]
    assert max(calls) == 8  # the eight candidates of an iteration in one call

    # The sampling MPC around the batched victim plans in the same batches: the same episodes
    # as around the native one (the linear MPC is the default on the pendulum, so the sampling
    # one is asked for through a spec that is not affine).
    spec = advshield.make_spec(env, "x0 * x0 < 0.25")
    mpc_kw = dict(spec=spec, options={"horizon": 30, "samples": 8, "iterations": 2, "elites": 2})
    native_mpc = advshield.make_mpc(env, weak, **mpc_kw)
    ours_mpc = advshield.make_mpc(env, batched, **mpc_kw)
    assert "sampling" in native_mpc.describe()
    calls.clear()
    r1 = advshield.rollouts(env, native_mpc, episodes=3, seed=2, steps=40)
    r2 = advshield.rollouts(env, ours_mpc, episodes=3, seed=2, steps=40)
    for key in ("return", "min_robustness", "steps"):
        np.testing.assert_array_equal(r1[key], r2[key])
    assert max(calls) == 8
    with pytest.raises(ValueError, match="horizonz"):
        advshield.make_mpc(env, weak, options={"horizonz": 3})


def test_the_stubs_declare_the_module():
    """python/advshield.pyi (copied beside the module) names every public function, class and
    member of the module, with the module's parameter names in order."""
    import ast
    import re
    stub_path = os.path.join(os.path.dirname(advshield.__file__), "advshield.pyi")
    tree = ast.parse(open(stub_path).read())
    declared = {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            declared[node.name] = [a.arg for a in node.args.args]
        elif isinstance(node, ast.ClassDef):
            members = set()
            for item in node.body:
                if isinstance(item, ast.FunctionDef):
                    members.add(item.name)
                elif isinstance(item, ast.AnnAssign):
                    members.add(item.target.id)
            declared[node.name] = members
    public = [n for n in dir(advshield) if not n.startswith("_")]
    assert sorted(public) == sorted(n for n in declared if n != "FloatArray")
    for name in public:
        obj = getattr(advshield, name)
        if isinstance(obj, type):
            if issubclass(obj, Exception):
                continue
            members = {m for m in dir(obj) if not m.startswith("_")}
            assert members == declared[name], name
        else:
            signature = obj.__doc__.splitlines()[0]
            params = re.findall(r"(\w+): ", signature[signature.index("(") + 1:signature.rindex(")")])
            assert params == declared[name], name


def test_the_python_example_runs(tmp_path):
    """examples/python/attack_hopper.py end to end (about 20 s): the hand replay of the worst
    BO state agrees with the attack's robustness."""
    env = dict(os.environ, ADVSHIELD_EXAMPLE_OUT=str(tmp_path))
    out = subprocess.run([sys.executable, os.path.join(SOURCE, "examples", "python", "attack_hopper.py")], env=env,
                         capture_output=True, text=True, check=True).stdout
    line = next(l for l in out.splitlines() if l.startswith("most violating evaluation"))
    attack, replay = re.findall(r"(-?\d+\.\d+)", line.split("robustness", 1)[1])
    assert float(attack) <= 0 and attack == replay
    assert (tmp_path / "example-python-platoon" / "metrics.json").exists()


def test_the_torchscript_example_runs(tmp_path):
    """examples/python/shield_torchscript_hopper.py end to end (about 40 s): the SB3-layout
    module exported to TorchScript acts exactly as the zoo network, and its shield is evaluated."""
    env = dict(os.environ, ADVSHIELD_EXAMPLE_OUT=str(tmp_path))
    script = os.path.join(SOURCE, "examples", "python", "shield_torchscript_hopper.py")
    out = subprocess.run([sys.executable, script], env=env, capture_output=True, text=True, check=True).stdout
    gap = float(re.search(r"largest action difference from the native network (\S+)", out).group(1))
    assert gap < 1e-4
    unsafe, total = map(int, re.search(r"BO attack on the TorchScript victim: (\d+) of (\d+)", out).groups())
    assert total == 400 and 0 < unsafe <= total
    m = json.load(open(tmp_path / "example-torchscript-hopper" / "pipeline" / "metrics.json"))
    assert m["defense"]["total"] > 0 and m["system"]["victim"].endswith("hopper-ppo-sb3-style.pt")
