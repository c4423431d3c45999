# Local profile (the default way to run): snakemake --workflow-profile workflow/profiles/local [target]
# Two cores as in the README; every job declares threads: so -c caps the numba/BLAS threads.
cores: 2
rerun-incomplete: true
show-failed-logs: true
printshellcmds: false
keep-going: false
latency-wait: 5
