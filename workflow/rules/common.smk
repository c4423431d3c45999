# Shared helpers: number formatting in file names, config look-ups, input functions.
# Nothing physical here: the physics is in bie/ and hmc/.
import zlib
from pathlib import Path

SPECIES = ["s", "f"]
PAIRS_ALL = ["ss", "ff", "sf", "fs"]
NUM = r"[0-9]+(\.[0-9]+)?"  # numbers in file names, written with fmt()


def fmt(x):
    """A number as it appears in file names and wildcards: 0.2, 2, 0.01."""
    s = f"{float(x):g}"
    if "e" in s:
        raise ValueError(f"number {x!r} cannot be written in a file name without an exponent")
    return s


def config_error(key, msg):
    raise ValueError(f"config key '{key}': {msg}")


# ---- consistency checks the JSON schema cannot express (each names its key) ----
def _check_config(c):
    cas = [c["species"][s]["ca"] for s in SPECIES]
    if len({fmt(x) for x in cas}) != len(cas):
        config_error("species", f"the two species need different Ca, got {cas}")
    H = 2.0 / c["confinement"]
    for y in c["migrate"]["heights"]:
        if not 1.0 < y < H - 1.0:
            config_error("migrate.heights", f"height {y} outside the slit 1 < y < H-1 = {H - 1:.4g}")
    for k in c["migrate"]["overrides"]:
        if k not in {fmt(y) for y in c["migrate"]["heights"]}:
            config_error(f"migrate.overrides.{k}", f"not one of migrate.heights {c['migrate']['heights']}")
    for p, ov in c["collide"]["overrides"].items():
        if p not in c["collide"]["pairs"]:
            config_error(f"collide.overrides.{p}", f"pair not in collide.pairs {c['collide']['pairs']}")
        for k in ov:
            if k not in {fmt(d) for d in c["collide"]["offsets"]}:
                config_error(f"collide.overrides.{p}.{k}", f"not one of collide.offsets {c['collide']['offsets']}")
    xf = {fmt(x) for x in c["xf"]}
    for need in ("0", "1"):
        if need not in xf:
            config_error("xf", f"must contain {need} (the pure suspension), got {c['xf']}")
    if c["master"]["finite_np"]:
        for x in c["xf"]:
            nf = round(x * c["hmc"]["np"])  # N_f as in hmc.sampler.species_numbers
            if 0 < x < 1 and min(nf, c["hmc"]["np"] - nf) < 2:
                config_error("master.finite_np", f"X_f = {x} leaves a species with < 2 of N_p = "
                             f"{c['hmc']['np']} particles; the finite-N_p master equation needs 2 (use false)")
    systems = c["systems"]
    f = c["figures"]
    if fmt(f["fig1"]["render_offset"]) not in {fmt(d) for d in c["collide"]["offsets"]}:
        config_error("figures.fig1.render_offset", f"not one of collide.offsets {c['collide']['offsets']}")
    if not c["tables"]["external"] and "sf" not in c["collide"]["pairs"]:
        config_error("collide.pairs", "fig1 renders an s-f collision: include sf")
    for s in f["fig2"]["systems"]:
        if s not in systems:
            config_error("figures.fig2.systems", f"unknown system {s!r} (systems: {list(systems)})")
        if "A" not in systems[s]["cases"]:
            config_error(f"systems.{s}.cases", "fig2 needs case A")
    for key, s in (("figures.fig2.nhat_system", f["fig2"]["nhat_system"]), ("figures.fig3.system", f["fig3"]["system"]),
                   ("figures.fig4.system", f["fig4"]["system"])):
        if s not in systems:
            config_error(key, f"unknown system {s!r} (systems: {list(systems)})")
    if fmt(f["fig2"]["nhat_xf"]) not in xf:
        config_error("figures.fig2.nhat_xf", f"not one of xf {c['xf']}")
    for x in f["fig3"]["xf"]:
        if fmt(x) not in xf:
            config_error("figures.fig3.xf", f"{x} not one of xf {c['xf']}")
    for key in ("fig3", "fig4"):
        s = f[key]["system"]
        if sorted(systems[s]["cases"]) != ["A", "B", "C"]:
            config_error(f"systems.{s}.cases", f"{key} needs cases A, B, C")


_check_config(config)

# ---- look-ups ----
CA = {sp: config["species"][sp]["ca"] for sp in SPECIES}
CA_BY_NAME = {fmt(v): v for v in CA.values()}
HEIGHTS = [fmt(y) for y in config["migrate"]["heights"]]
OFFSETS = [fmt(d) for d in config["collide"]["offsets"]]
XF = [fmt(x) for x in config["xf"]]
SYSTEMS = list(config["systems"])
CASES = sorted({c for s in SYSTEMS for c in config["systems"][s]["cases"]})
REPLICAS = [str(r) for r in range(config["hmc"]["replicas"])]
EXTERNAL = config["tables"]["external"]
TABLES = EXTERNAL if EXTERNAL else "results/tables"


def _alt(values):
    return "|".join(sorted({str(v).replace(".", r"\.") for v in values}, key=len, reverse=True))


wildcard_constraints:
    ca=_alt(CA_BY_NAME),
    sp="s|f",
    y=_alt(HEIGHTS),
    pair=_alt(config["collide"]["pairs"]),
    a="s|f",
    b="s|f",
    d=_alt(OFFSETS),
    system=_alt(SYSTEMS),
    case="A|B|C",
    xf=_alt(XF),
    r=r"[0-9]+",


def shape_of(sp):
    return f"results/shapes/Ca{fmt(CA[sp])}.vtu"


def pair_species(pair):
    return pair[0], pair[1]


def canonical_pair(a, b):
    """The simulated pair (a config collide.pairs entry) for the table of a after b."""
    for p in (a + b, b + a):
        if p in config["collide"]["pairs"]:
            return p
    raise ValueError(f"no collide pair for {a}{b}: add {a}{b} or {b}{a} to collide.pairs")


def setting(stage, key, *path):
    """Stage setting with the per-job override (config <stage>.overrides.<path>...)."""
    ov = config[stage].get("overrides", {})
    for p in path:
        ov = ov.get(p, {}) if isinstance(ov, dict) else {}
    if key in ov:
        return ov[key]
    if key in config[stage] and key != "overrides":
        return config[stage][key]
    return config["bie"][key]


def table_path(name):
    return f"{TABLES}/{name}.csv"


def required_species(xf, case):
    """Species whose tables an (X_f, case) point reads (hmc.tables.required_species)."""
    x = float(xf)
    if case != "A":
        return SPECIES
    if x == 0.0:
        return ["s"]
    if x == 1.0:
        return ["f"]
    return SPECIES


def tables_for(xf, case):
    sps = required_species(xf, case)
    return [table_path(f"migration_{s}") for s in sps] + [table_path(f"collision_{a}{b}") for a in sps for b in sps]


def hmc_seed(system, case, xf, r):
    """Independent, reproducible seed per HMC job (config hmc.seed + a stable hash of the point)."""
    return config["hmc"]["seed"] * 1_000_003 + zlib.crc32(f"{system}/{case}/{xf}/{r}".encode()) % 1_000_003


def hmc_points(system, cases=None, xf=None):
    cases = cases or config["systems"][system]["cases"]
    xf = xf or XF
    return expand("results/hmc/{system}/{case}/xf{xf}.json", system=system, case=cases, xf=xf)


def master_points(system, cases=None, xf=None):
    cases = cases or config["systems"][system]["cases"]
    xf = xf or XF
    return expand("results/master/{system}/{case}/xf{xf}.json", system=system, case=cases, xf=xf)


def all_tables():
    return [table_path(f"migration_{s}") for s in SPECIES] + [table_path(f"collision_{p}") for p in PAIRS_ALL]
