# Margination pipeline (Kumar & Graham): bie tables -> hmc / master equation -> figures.
#   snakemake -c2 results/fig2.pdf                                   (fast preset, default)
#   snakemake -c2 all --configfile workflow/config/paper.yaml        (paper preset)
# Rules: workflow/rules/*.smk; configuration keys: workflow/schemas/config.schema.yaml.
from snakemake.utils import min_version, validate

min_version("8.10")

# The fast preset is the default; a preset given with --configfile replaces it
# (instead of being merged into it), so no key of fast.yaml leaks into paper/smoke.
if not workflow.overwrite_configfiles:

    configfile: "workflow/config/fast.yaml"


validate(config, "workflow/schemas/config.schema.yaml")


include: "workflow/rules/common.smk"
include: "workflow/rules/bie.smk"
include: "workflow/rules/hmc.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/benchmarks.smk"


rule all:
    input:
        expand("results/fig{n}.{ext}", n=[1, 2, 3, 4], ext=["pdf", "csv"]),
    default_target: True
