# Default profile: Snakemake loads it for every command run in the repository root (it looks for
# profiles/default there; ./profiles is a link to workflow/profiles).  `--workflow-profile none`
# skips it, `--workflow-profile workflow/profiles/slurm` replaces it.
# Two cores as in the README (-c N overrides); every job declares threads: so -c caps the
# numba/BLAS threads.
#
# Resuming a stopped run: a plain rerun of the same command resumes it.
#  * Ctrl-C: Snakemake stops its jobs, removes their partial outputs and its lock; the jobs that
#    were running are marked incomplete and rerun-incomplete reruns them.
#  * kill -9, a lost session or a power cut leave Snakemake's lock (.snakemake/locks) behind:
#    check that no job of the old run is still running (ps), then `snakemake --unlock` once
#    and rerun; the incomplete jobs are rerun from scratch.
cores: 2
rerun-incomplete: true
show-failed-logs: true
printshellcmds: false
keep-going: false
latency-wait: 5
