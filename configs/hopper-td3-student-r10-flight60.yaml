# The DAgger student of hopper-td3-dagger-library-r10 (10 rounds from the plan library, 13 of
# the 31 certified states kept), deployed as a fixed fallback with the flight limit
# aux.flight_steps: 60 (0 = none), replayed on the certified states only. On a copy of the
# r10 run's directory, its student copied out first:
#   cp runs/hopper-td3-dagger-library-r10/aux.policy runs/students/hopper-td3-dagger-library-r10.policy
#   cp -r runs/hopper-td3-dagger-library-r10 runs/hopper-td3-student-r10-flight60
#   advshield run configs/hopper-td3-student-r10-flight60.yaml --out runs/hopper-td3-student-r10-flight60
name: hopper-td3-student-r10-flight60
env: hopper
victim: ../zoo/hopper-td3/hopper-td3.policy
seed: 0
attack:
  eps: 0.11
  safe_start_only: true
random:
  samples: 10000
bo:
  stride: 10
  calls: 40
  initial: 10
ceiling:
  max_states: 200
features:
  enabled: true
  fractions: [0.2]
detector:
  kind: mlp
  data: [bo, random]
aux:
  policy: ../runs/students/hopper-td3-dagger-library-r10.policy
  flight_steps: 60
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: recoverable
