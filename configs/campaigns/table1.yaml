# Our Table 1 (docs/results.md): one pipeline per benchmark row, at the budgets of each config.
#   advshield campaign --file configs/campaigns/table1.yaml --threads 2
#   mpirun -n 16 advshield campaign --file configs/campaigns/table1.yaml --threads 4   (docs/cluster.md)
# Days of CPU on one machine; resumable: rerun the same command after an interruption.
configs:
  - ../pendulum-ddpg.yaml
  - ../car-platoon-4-ddpg.yaml
  - ../car-platoon-8-ddpg.yaml
  - ../helicopter-ddpg.yaml
  - ../f16-ppo.yaml
  - ../hopper-ppo.yaml
  - ../hopper-sac.yaml
  - ../hopper-td3.yaml
out_root: ../../runs
