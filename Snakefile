# Margination pipeline (Kumar & Graham): bie tables -> hmc / master equation -> figures.
#   snakemake -c2 results/fig2.pdf                                   (fast preset, default)
#   snakemake -c2 all --configfile workflow/config/paper.yaml        (paper preset)
#   snakemake -c2 results/fig6.pdf --configfile workflow/config/platelets.yaml   (a mixture of sizes)
# Rules: workflow/rules/*.smk; configuration keys: workflow/schemas/config.schema.yaml.
from snakemake.utils import min_version, validate

min_version("8.10")

# The fast preset is the default.  Snakemake puts the --configfile/--config values into
# `config` before it reads this file, so a preset given on the command line is already
# here (every preset has `preset:`); fast.yaml is read only without one, hence it is
# never merged under paper/smoke (no key of fast.yaml leaks into them).
if "preset" not in config:

    configfile: "workflow/config/fast.yaml"


validate(config, "workflow/schemas/config.schema.yaml")


include: "workflow/rules/common.smk"
include: "workflow/rules/bie.smk"
include: "workflow/rules/hmc.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/benchmarks.smk"
include: "workflow/rules/suspension.smk"
include: "workflow/rules/mixtures.smk"


# One run executing jobs per working directory (common.smk hold_run_lock).
onstart:
    hold_run_lock()


rule all:
    input:
        expand("results/fig{n}.{ext}", n=[1, 2, 3, 4], ext=["pdf", "csv"]),
    default_target: True
