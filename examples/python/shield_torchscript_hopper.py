#!/usr/bin/python3
"""Attack and shield a stable-baselines3-style PPO policy on Hopper, exported to TorchScript.

    cmake --preset release && cmake --build --preset release
    PYTHONPATH=build/python /usr/bin/python3 examples/python/shield_torchscript_hopper.py

A PPO policy trained with stable-baselines3 (`MlpPolicy`, net_arch [64, 64], tanh, with
`VecNormalize`) acts as action_net(policy_net(normalise(obs))), clipped to the action space.
`Sb3Actor` below is that computation as a torch module with SB3's attribute names, and
`Sb3Actor.from_sb3(model, vec_normalize)` copies the weights out of a real SB3 model. This
machine has no stable-baselines3, so the example fills the same layout from the zoo's
hopper-ppo network (a 64-64 tanh PPO actor with running observation statistics, like
SB3's). Then:

1. It exports the module with torch.jit.script and loads the .pt file as the victim
   (`load_policy("....pt", env)`). It checks the actions against the native .policy file.
2. It runs a BO attack on every 100th state of the victim's safe nominal trajectory.
3. It runs a reduced pipeline on the TorchScript victim: a BO attack, a random-forest
   detector, the zoo's SAC victim as the fallback, the shield, and its evaluation. The
   result is a metrics dict with the defense success and the shield's return change.
About two minutes on two cores. Needs Debian's python3-torch.
"""
import os
import sys

import h5py
import numpy as np
import torch

import advshield

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
RUNS = os.environ.get("ADVSHIELD_EXAMPLE_OUT", os.path.join(ROOT, "runs"))  # where results go


class Sb3Actor(torch.nn.Module):
    """The deterministic action of an SB3 MlpPolicy behind VecNormalize, as one module."""

    def __init__(self, obs_dim, act_dim, hidden=(64, 64)):
        super().__init__()
        layers, width = [], obs_dim
        for h in hidden:
            layers += [torch.nn.Linear(width, h), torch.nn.Tanh()]
            width = h
        self.policy_net = torch.nn.Sequential(*layers)  # SB3: policy.mlp_extractor.policy_net
        self.action_net = torch.nn.Linear(width, act_dim)  # SB3: policy.action_net
        self.register_buffer("obs_mean", torch.zeros(obs_dim))  # SB3: vec_normalize.obs_rms.mean
        self.register_buffer("obs_var", torch.ones(obs_dim))  # SB3: vec_normalize.obs_rms.var
        self.register_buffer("act_low", -torch.ones(act_dim))
        self.register_buffer("act_high", torch.ones(act_dim))
        self.obs_epsilon = 1e-8  # SB3: vec_normalize.epsilon
        self.obs_clip = 10.0  # SB3: vec_normalize.clip_obs

    def forward(self, obs):
        x = torch.clamp((obs - self.obs_mean) / torch.sqrt(self.obs_var + self.obs_epsilon), -self.obs_clip,
                        self.obs_clip)
        a = self.action_net(self.policy_net(x))
        return torch.max(torch.min(a, self.act_high), self.act_low)  # SB3's predict() clips to the box

    @staticmethod
    def from_sb3(model, vec_normalize):
        """The actor of a trained SB3 PPO `model` (MlpPolicy) and its VecNormalize wrapper."""
        p = model.policy
        actor = Sb3Actor(p.observation_space.shape[0], p.action_space.shape[0],
                         [m.out_features for m in p.mlp_extractor.policy_net if isinstance(m, torch.nn.Linear)])
        actor.policy_net.load_state_dict(p.mlp_extractor.policy_net.state_dict())
        actor.action_net.load_state_dict(p.action_net.state_dict())
        with torch.no_grad():
            actor.obs_mean.copy_(torch.as_tensor(vec_normalize.obs_rms.mean))
            actor.obs_var.copy_(torch.as_tensor(vec_normalize.obs_rms.var))
            actor.act_low.copy_(torch.as_tensor(p.action_space.low))
            actor.act_high.copy_(torch.as_tensor(p.action_space.high))
        actor.obs_epsilon, actor.obs_clip = float(vec_normalize.epsilon), float(vec_normalize.clip_obs)
        return actor


def actor_from_policy_file(path):
    """The same layout filled from an advshield .policy file (docs/policy-format.md) whose
    output is clipped to [-1, 1] and whose action bounds are [-1, 1] (Hopper's): then the
    file's rescaling of [-1, 1] onto the bounds is the identity and SB3's clip is the same."""
    with h5py.File(path, "r") as f:
        if (f.attrs["output_squash"] != b"clip" or not np.all(f["action_low"][()] == -1)
                or not np.all(f["action_high"][()] == 1)):
            sys.exit(f"{path}: the SB3 layout here needs a clipped output and action bounds [-1, 1]")
        n = int(f.attrs["num_layers"])
        weights = [(f[f"layers/{k}/weight"][()], f[f"layers/{k}/bias"][()]) for k in range(n)]
        actor = Sb3Actor(weights[0][0].shape[1], weights[-1][0].shape[0], [w.shape[0] for w, _ in weights[:-1]])
        linears = [m for m in actor.policy_net if isinstance(m, torch.nn.Linear)] + [actor.action_net]
        with torch.no_grad():
            for layer, (w, b) in zip(linears, weights):
                layer.weight.copy_(torch.as_tensor(w))
                layer.bias.copy_(torch.as_tensor(b))
            actor.obs_mean.copy_(torch.as_tensor(f["obs_mean"][()]))
            actor.obs_var.copy_(torch.as_tensor(f["obs_var"][()]))
            actor.act_low.copy_(torch.as_tensor(f["action_low"][()]))
            actor.act_high.copy_(torch.as_tensor(f["action_high"][()]))
        actor.obs_epsilon, actor.obs_clip = float(f.attrs["obs_epsilon"]), float(f.attrs["obs_clip"])
    return actor


def main():
    os.makedirs(RUNS, exist_ok=True)
    zoo = os.path.join(ROOT, "zoo", "hopper-ppo", "hopper-ppo.policy")
    pt = os.path.join(RUNS, "hopper-ppo-sb3-style.pt")
    torch.jit.script(actor_from_policy_file(zoo).float().eval()).save(pt)

    env = advshield.make_env("hopper", {"health": "paper"})
    victim = advshield.load_policy(pt, env)
    native = advshield.load_policy(zoo, env)
    gap = max(np.abs(victim.act(o) - native.act(o)).max() for o in (env.reset(seed) for seed in range(32)))
    print(f"TorchScript victim {pt}: largest action difference from the native network {gap:.2e}")
    if not gap < 1e-4:
        sys.exit("the exported module does not compute the zoo policy")

    out = os.path.join(RUNS, "example-torchscript-hopper")
    a = advshield.attack(env, victim, method="bo", eps=0.11, stride=100, seed=0, threads=2, out=out,
                         bo={"calls": 40, "initial": 10})
    print(f"BO attack on the TorchScript victim: {a['unsafe']} of {a['evaluations']} evaluations unsafe")

    config = os.path.join(out, "pipeline.yaml")
    with open(config, "w") as f:
        f.write(f"""name: hopper-sb3-style-quick
env: hopper
env_options: {{health: paper}}
victim: {pt}
seed: 0
attack: {{eps: 0.11}}
random: {{enabled: false}}
bo: {{stride: 100, calls: 20, initial: 8}}
ceiling: {{enabled: false}}
features: {{enabled: false}}
detector: {{kind: forest, data: [bo]}}
aux: {{policy: {os.path.join(ROOT, "zoo", "hopper-sac", "hopper-sac.policy")}}}
evaluate: {{episodes: 50, c_sweep: 0, reattack: false}}
report: {{figures: false}}
""")
    m = advshield.run(config, os.path.join(out, "pipeline"), threads=2)
    d, p = m["defense"], m["performance"]
    print(f"shield (forest detector, SAC fallback): defense success {d['count']}/{d['total']}, "
          f"return change {100 * p['relative_change']:+.2f}% over {p['episodes']} paired episodes")


if __name__ == "__main__":
    main()
