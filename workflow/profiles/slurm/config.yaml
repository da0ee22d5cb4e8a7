# Snakemake 7 profile for a Slurm cluster (docs/campaign.md); Debian bookworm's snakemake is 7.21:
#   crackscan campaign --recordings R.csv --out DIR --profile slurm [--jobs 50]
# The built-in Slurm executor of Snakemake 7.19+ (`slurm: true`, the --slurm option) submits every
# job with sbatch and runs it there with `srun -n1`; it maps the rules' declarations:
#   threads                 -> sbatch --cpus-per-task   (crackscan campaign --threads)
#   resources mem_mb [MiB]  -> sbatch --mem             (--mem-mb)
#   resources runtime [min] -> sbatch -t                (--runtime-min)
#   slurm_partition         -> sbatch -p (default: the partition sinfo marks default)
#   slurm_account           -> sbatch -A (default: guessed from sacct, else none)
#   slurm_extra             -> passed to sbatch as it is (e.g. GPUs)
# Job states come from sacct, or from `scontrol show job` where accounting is off.
# Snakemake 8 is different: `executor: slurm` (snakemake-executor-plugin-slurm) in a
# config.v8+.yaml; this file is for 7.x.
# The index rule runs on the submitting host (localrules). The campaign folder must be on a file
# system that the nodes share.
slurm: true
# Jobs in the queue at once; `crackscan campaign --jobs N` overrides it.
jobs: 100
# Outputs written on a node can take a while to show up on the submitting host (NFS).
latency-wait: 60
# One status check per second at most. Snakemake 7.21's Slurm executor turns any value above 1
# into one check every 33 s (it sleeps 1/rate between rounds), which also delays the end of a
# campaign by as much; lower it (e.g. 0.2) on a busy cluster.
max-status-checks-per-second: 1
# Every rule declares threads, mem_mb and runtime from campaign.yaml (--threads, --mem-mb,
# --runtime-min of crackscan campaign); set the site's partition or account here, e.g.
#   - slurm_partition=cpu
#   - slurm_account=bridge-inspection
default-resources:
  - runtime=120
# Per rule, e.g. the GPU stages of `crackscan campaign --split-stages` on GPU nodes:
# set-resources:
#   - masks:slurm_partition=gpu
#   - masks:slurm_extra='--gres=gpu:1'
