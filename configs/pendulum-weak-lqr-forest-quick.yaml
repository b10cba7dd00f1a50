# pendulum-weak-lqr-quick with a forest detector and the LQR as the fallback: a pipeline that
# trains no network, so it runs in builds without libtorch (tests/run/, the sanitizer builds).
name: pendulum-weak-lqr-forest-quick
env: pendulum
victim: "0.35*lqr"     # a deliberately weak controller: 0.35 x the LQR gain
seed: 1                # as pendulum-weak-lqr-quick.yaml
attack:
  eps: 0.08
  safe_start_only: true    # perturbed states must satisfy the spec (docs/pipeline.md)
random:
  samples: 2000
bo:
  stride: 20
  calls: 20
  initial: 8
  candidates: 1000
detector:
  kind: forest
  data: [bo, random]
  max_safe: 4000
  max_unsafe: 4000
  trees: 20
aux:
  policy: lqr
evaluate:
  episodes: 200
  c_sweep: 4
  c_sweep_episodes: 100
