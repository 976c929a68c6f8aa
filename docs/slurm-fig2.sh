#!/usr/bin/env bash
# The Fig. 2 campaign as a Slurm job array: 16 disjoint shards, then one merge.
#   sbatch docs/slurm-fig2.sh
#   sbatch --dependency=afterok:<array job id> --wrap \
#     'shepherd merge recordings/fig2-shard-* --out recordings/fig2'
#SBATCH --job-name=shepherd-fig2
#SBATCH --array=1-16
#SBATCH --cpus-per-task=4
#SBATCH --time=01:00:00
set -euo pipefail
# Each task runs its slice on its own cores; rerunning a task resumes it.
shepherd sweep experiments/fig2.toml \
  --shard "${SLURM_ARRAY_TASK_ID}/16" \
  --jobs "${SLURM_CPUS_PER_TASK}" \
  --out "recordings/fig2-shard-${SLURM_ARRAY_TASK_ID}" --quiet
