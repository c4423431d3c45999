# SLURM profile (snakemake-executor-plugin-slurm: pip install -e ".[slurm]"):
#   snakemake --workflow-profile workflow/profiles/slurm --configfile workflow/config/paper.yaml all
# Every job is one sbatch allocation (sacct lists it) with its rule's resources: mem_mb and
# runtime (minutes) in workflow/rules/*.smk, threads below (--cpus-per-task; the jobs pass them
# on to numba as --threads). The figures behind them: data/cluster/README.md; the local
# single-node SLURM that tries this profile: docs/cluster.md.
executor: slurm
jobs: 100                     # jobs queued at once
latency-wait: 120             # shared file systems are slow to show new files
retries: 1                    # resubmit a failed job once (node failure, preemption, a time limit: docs/cluster.md)
rerun-incomplete: true
show-failed-logs: true
max-jobs-per-second: 5
# Job states from squeue, not sacct: sacct reports a cancelled job as 'CANCELLED by <uid>', which
# plugin 2.8 does not recognise (the run waits for the job without end); squeue reports
# 'CANCELLED', a failure that the retry above resubmits. The plugin itself falls back to sacct
# where the cluster's MinJobAge is below 3x slurm-init-seconds-before-status-checks (40 s).
slurm-status-command: squeue
# Your cluster's account and partition: uncomment both and set them (the plugin otherwise
# guesses the account and takes the default partition).
default-resources:
  # slurm_account: "myaccount"
  # slurm_partition: "compute"
# Two threads for the boundary-integral rules (1.6-1.8x on 2 threads, data/cluster/README.md),
# one for the rest (the rules' own threads:).
set-threads:
  shape: 2
  migrate: 2
  collide: 2
  collide_render: 2
  suspension: 2
