#!/bin/bash
# One advshield pipeline spread over the ranks of a Slurm job (docs/cluster.md).
#   sbatch --nodes=4 --ntasks-per-node=8 --cpus-per-task=4 examples/cluster/advshield.sbatch configs/hopper-ppo.yaml
# The run directory (runs/NAME) must be on a file system that every node sees. A job that
# fails or hits its time limit is resumed by submitting it again: finished stages are skipped.
#SBATCH --job-name=advshield
#SBATCH --time=24:00:00
#SBATCH --output=advshield-%j.out
set -euo pipefail
config=${1:?usage: sbatch [slurm options] examples/cluster/advshield.sbatch CONFIG.yaml [advshield run options]}
shift
name=$(basename "$config" .yaml)
BIN=${ADVSHIELD_BIN:-build/bin/advshield}
# One rank per task, one thread per CPU of the task; libtorch inside each rank stays single-threaded.
srun --mpi=pmix "$BIN" run "$config" --threads "${SLURM_CPUS_PER_TASK:-1}" --out "runs/$name" "$@"
