# SLURM profile (snakemake-executor-plugin-slurm: pip install -e ".[slurm]"):
#   snakemake --workflow-profile workflow/profiles/slurm --configfile workflow/config/paper.yaml all
# Every job is one sbatch allocation with the resources below (runtime in minutes, memory in MB);
# threads become --cpus-per-task and the jobs pass them on to numba (--threads {threads}).
# Set your account/partition here or with --default-resources slurm_account=... slurm_partition=...
executor: slurm
jobs: 100                     # jobs queued at once
latency-wait: 120             # shared file systems are slow to show new files
retries: 1                    # resubmit a failed job once (node failures, preemption)
rerun-incomplete: true
show-failed-logs: true
max-jobs-per-second: 5
default-resources:
  mem_mb: 1000
  runtime: 30
  # slurm_account: "myaccount"
  # slurm_partition: "compute"
set-threads:
  shape: 2
  migrate: 4
  collide: 4
  collide_render: 4
  suspension: 2                 # GGEM kernels scale 1.6x on 2 threads; more seeds beat more threads
set-resources:
  shape: {mem_mb: 2000, runtime: 60}
  migrate: {mem_mb: 4000, runtime: 240}
  collide: {mem_mb: 4000, runtime: 480}
  collide_render: {mem_mb: 4000, runtime: 480}
  # suspension: runtime per segment from config suspension.minutes_per_strain (the rule's own)
  suspension_stats: {mem_mb: 2000, runtime: 20}
  calibrate: {mem_mb: 2000, runtime: 60}
  migration_table: {mem_mb: 1000, runtime: 10}
  collision_table: {mem_mb: 1000, runtime: 10}
  hmc: {mem_mb: 1000, runtime: 60}
  hmc_point: {mem_mb: 1000, runtime: 10}
  master: {mem_mb: 4000, runtime: 60}
  fig1: {mem_mb: 4000, runtime: 20}
  fig2: {mem_mb: 2000, runtime: 20}
  fig3: {mem_mb: 2000, runtime: 20}
  fig4: {mem_mb: 2000, runtime: 20}
# The many short model jobs (seconds each) go to SLURM in bundles of 40 per allocation.
groups:
  hmc: model
  hmc_point: model
  master: model
group-components:
  model: 40
