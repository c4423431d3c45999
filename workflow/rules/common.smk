# Shared helpers: number formatting in file names, config look-ups, input and params functions
# of every rule (kept here so that the rule files hold rules only).
# Nothing physical here: the physics is in bie/ and hmc/; the table names and the slit come from
# the bie -> hmc table contract (margio.tables), the species a point needs from hmc.model.
import fcntl
import json
import math
import os
import types
import zlib
from pathlib import Path

from snakemake.exceptions import WorkflowError

from hmc.sampler import check_observations, check_species_numbers
from hmc.model import present_species, required_species
from hmc.suspension_runs import check_run_species
from margio import tables as contract
from margio.tables import accessible, slit_width

SPECIES = list(contract.SPECIES)
PAIRS_ALL = list(contract.PAIRS)


def fmt(x):
    """A number as it appears in file names and wildcards: 0.2, 2, 0.01."""
    s = f"{float(x):g}"
    if "e" in s:
        raise ValueError(f"number {x!r} cannot be written in a file name without an exponent")
    return s


def config_error(key, msg):
    raise ValueError(f"config key '{key}': {msg}")


def _table_names():
    """File names of the six tables (margio.tables: migration_<sp>.csv, collision_<ab>.csv)."""
    return [contract.MIGRATION.filename(s) for s in SPECIES] + [contract.COLLISION.filename(p) for p in PAIRS_ALL]


# ---- consistency checks the JSON schema cannot express (each names its key) ----
def _nonfinite(node, path=""):
    """Dotted keys of every NaN/inf number in the config (JSON Schema cannot refuse NaN)."""
    if isinstance(node, dict):
        return [k for key, v in node.items() for k in _nonfinite(v, f"{path}.{key}" if path else str(key))]
    if isinstance(node, list):
        return [k for i, v in enumerate(node) for k in _nonfinite(v, f"{path}[{i}]")]
    if isinstance(node, float) and not math.isfinite(node):
        return [path]
    return []


def _check_config(c):
    bad = _nonfinite(c)
    if bad:
        config_error(bad[0], "NaN/inf is not a value")
    for key, values in (("migrate.heights", c["migrate"]["heights"]), ("collide.offsets", c["collide"]["offsets"]),
                        ("xf", c["xf"])):
        names = [fmt(v) for v in values]
        if len(set(names)) != len(names):
            config_error(key, f"values {values} map to the same file names {names}; make them distinct at 6 digits")
    h = c["hmc"]
    try:  # the sampler's own rule
        check_observations(h["strain"], h["obs_every"])
    except ValueError as e:
        config_error("hmc.obs_every", str(e))
    for x in c["xf"]:
        try:  # the sampler's own rule (it would refuse the job)
            check_species_numbers(x, h["np"], present_species(x))
        except ValueError as e:
            config_error("xf", f"not a whole number of particles: {e}")
    cas = [c["species"][s]["ca"] for s in SPECIES]
    if len({fmt(x) for x in cas}) != len(cas):
        config_error("species", f"the two species need different Ca, got {cas}")
    lo, hi = accessible(slit_width(c["confinement"]))
    if c["migrate"]["geometry"] == "slit":
        hi = slit_width(c["confinement"]) / 2   # slit runs give v_m on (1, H/2]; odd about H/2
    for y in c["migrate"]["heights"]:
        if not lo < y <= hi:
            config_error("migrate.heights", f"height {y} outside {lo:g} < y ≤ {hi:.4g} "
                         f"(migrate.geometry {c['migrate']['geometry']})")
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
    ext = c["tables"]["external"]
    if ext:
        # a folder that is not there must stop the run, not leave "Nothing to be done" with old figures
        if not Path(ext).is_dir():
            config_error("tables.external", f"{ext!r} is not a folder (relative to the working directory "
                         f"{os.getcwd()}); give the folder of the precomputed tables, or \"\" to compute them")
        missing = [t for t in _table_names() if not (Path(ext) / t).is_file()]
        if missing:
            config_error("tables.external", f"folder {ext!r} lacks {', '.join(missing)}")
    if not ext and contract.STIFF + contract.FLOPPY not in c["collide"]["pairs"]:
        config_error("collide.pairs", f"fig1 renders a stiff-floppy collision: include "
                     f"{contract.STIFF + contract.FLOPPY}")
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
    if f["fig5"]["system"] not in systems:
        config_error("figures.fig5.system", f"unknown system {f['fig5']['system']!r} (systems: {list(systems)})")
    for x in f["fig5"]["runs"]:
        try:
            ok = 0 <= float(x) <= 1
        except ValueError:
            ok = False
        if not ok:
            config_error(f"figures.fig5.runs.{x}", "the key must be an X_f in [0, 1]")
    for key in ("fig3", "fig4"):
        s = f[key]["system"]
        if sorted(systems[s]["cases"]) != ["A", "B", "C"]:
            config_error(f"systems.{s}.cases", f"{key} needs cases A, B, C")
    _check_suspension(c)
    for name, s in systems.items():
        if s["parameters"] == "calibrated" and not can_calibrate(name, c):
            need = ("X_f 0.5" if s.get("calibration", "two_step") == "joint"
                    else "X_f 0 and 0.5 (or systems.{name}.calibration: joint, the mixture alone)")
            config_error(f"systems.{name}.parameters", f"calibrated needs the B runs of {need}: "
                         f"set suspension.runs.{name} to include them")


def calibration_xf(name, c=None):
    """The X_f whose B statistics calibrate a system: 0 and 0.5 (systems.<name>.calibration:
    two_step, the paper's); joint: 0.5, and 0 where it was run (hmc.calibrate.fit_joint)."""
    c = c or config
    if c["systems"][name].get("calibration", "two_step") == "joint":
        runs = {fmt(x) for x in c["suspension"]["runs"].get(name, [])}
        return [x for x in ("0", "0.5") if x in runs]
    return ["0", "0.5"]


def can_calibrate(name, c=None):
    """Whether suspension.runs has the B runs that calibrate the system."""
    c = c or config
    runs = {fmt(x) for x in c["suspension"]["runs"].get(name, [])}
    return "0.5" in runs and set(calibration_xf(name, c)) <= runs


def suspension_setting(system, xf, key, c=None):
    """suspension.<key> of the runs of one (system, X_f): its suspension.overrides entry if any
    (the scheme, when the section names none: bie.scheme)."""
    c = c or config
    u = c["suspension"]
    default = u[key] if key != "scheme" else u.get("scheme", c["bie"]["scheme"])
    return u.get("overrides", {}).get(system, {}).get(fmt(float(xf)), {}).get(key, default)


def point_runs(system, xf, c=None):
    """The runs of one (system, X_f) as (start, seed) pairs: suspension.seeds with start, one
    start for all of them or (an override's list) one a seed."""
    seeds, start = (suspension_setting(system, xf, k, c) for k in ("seeds", "start"))
    starts = start if isinstance(start, list) else [start] * len(seeds)
    return list(zip(starts, (int(s) for s in seeds)))


def run_name(system, xf, start, seed):
    """A run's folder under results/suspension/<system>/xf<X_f>/: s<seed>, or <start>_s<seed> where
    the point's runs have a start each."""
    return f"{start}_s{seed}" if isinstance(suspension_setting(system, xf, "start"), list) else f"s{seed}"


def run_start_seed(w):
    """(start, seed) of the run named by the wildcards; a name that is not one of the point's
    runs (:func:`run_name` of :func:`point_runs`) is refused."""
    for start, seed in point_runs(w.system, w.xf):
        if run_name(w.system, w.xf, start, seed) == w.run:
            return start, seed
    raise ValueError(f"results/suspension/{w.system}/xf{w.xf}/{w.run}: not a run of this point "
                     f"(suspension.seeds and start: {point_runs(w.system, w.xf)})")


def bi_stats(system, xf, c=None):
    """The B statistics of one (system, X_f): the committed ones (suspension.source: data,
    <suspension.data>/<system>_xf<X_f>.json) or this workflow's (source: run)."""
    u = (c or config)["suspension"]
    if u["source"] == "data":
        return f"{u['data']}/{system}_xf{xf}.json"
    return f"results/suspension/{system}/xf{xf}.json"


def _check_suspension(c):
    """The suspension section: systems known, whole species counts, a box that can hold N,
    and segment >= checkpoint_every >= record (bie refuses the rest itself)."""
    from bie.scenes.suspension import species_counts, suspension_box

    u = c["suspension"]
    for sysname, xfs in u["runs"].items():
        if sysname not in c["systems"]:
            config_error(f"suspension.runs.{sysname}", f"unknown system (systems: {list(c['systems'])})")
        names = [fmt(x) for x in xfs]
        if len(set(names)) != len(names):
            config_error(f"suspension.runs.{sysname}", f"X_f {xfs} map to the same file names")
        for x in xfs:
            try:
                species_counts(u["n"], x)
            except ValueError as e:
                config_error(f"suspension.runs.{sysname}", str(e))
        try:
            suspension_box(u["n"], c["systems"][sysname]["phi_v"], c["confinement"])
        except ValueError as e:
            config_error(f"systems.{sysname}.phi_v", f"suspension of N = {u['n']}: {e}")
    for sysname, per in u.get("overrides", {}).items():
        for x in per:
            if fmt(float(x)) not in {fmt(v) for v in u["runs"].get(sysname, [])}:
                config_error(f"suspension.overrides.{sysname}", f"X_f {x} is not among "
                             f"suspension.runs.{sysname}")
    for sysname, xfs in u["runs"].items():
        for x in xfs:
            seeds, start = (suspension_setting(sysname, x, k, c) for k in ("seeds", "start"))
            where = f"suspension.overrides.{sysname}.{fmt(x)}"
            if isinstance(start, list):
                if len(start) != len(seeds):
                    config_error(where, f"start lists {len(start)} starts for {len(seeds)} seeds: one a seed")
                if len(set(start)) > 1 and suspension_setting(sysname, x, "burn_in", c) is None:
                    config_error(where, "runs from different starts are combined only past a burn-in "
                                 "(the strain by which they have forgotten their start): set burn_in")
            runs = point_runs(sysname, x, c)
            if len(set(runs)) < len(runs):
                config_error(where if sysname in u.get("overrides", {}) else "suspension.seeds",
                             f"a run (start, seed) is listed twice: {sorted(runs)}")
    if u["segment"] > u["strain"]:
        config_error("suspension.segment", f"{u['segment']} exceeds suspension.strain {u['strain']}")
    if u["checkpoint_every"] > u["segment"]:
        config_error("suspension.checkpoint_every", f"{u['checkpoint_every']} exceeds the segment "
                     f"{u['segment']}: a job would end without a checkpoint of its own")
    if u["record"] > u["checkpoint_every"]:
        config_error("suspension.record", f"{u['record']} exceeds checkpoint_every {u['checkpoint_every']}")
    n_rec = u["strain"] / u["record"]
    if n_rec < 8:
        config_error("suspension.record", f"only {n_rec:g} records over the run: the statistics need 8")
    # like with like: B beside H only where both use one mesh and the same capsules
    if u["source"] == "run" and u["nsub"] != c["bie"]["nsub"]:
        config_error("suspension.nsub", f"{u['nsub']} differs from bie.nsub {c['bie']['nsub']}: the B runs "
                     "and the model's tables must use one mesh")
    if u["source"] == "data":
        for sysname, xfs in u["runs"].items():
            for x in xfs:
                f = bi_stats(sysname, fmt(x), c)
                if not os.path.isfile(f):
                    config_error(f"suspension.runs.{sysname}", f"source data: no {f} (the committed B "
                                 "statistics); use source: run to simulate them")
                with open(f) as fh:
                    d = json.load(fh)
                runs = point_runs(sysname, x, c)
                starts = sorted({st for st, _ in runs})
                want = dict(nsub=c["bie"]["nsub"], phi=c["systems"][sysname]["phi_v"], xf=float(x),
                            ca=[c["species"][sp]["ca"] for sp in contract.SPECIES],
                            confinement=c["confinement"], bending=c["bie"]["bending"],
                            repulsion=list(suspension_setting(sysname, x, "repulsion", c)),
                            start=starts[0] if len(starts) == 1 else starts)
                for k, v in want.items():
                    # statistics from before the stratified start have no "start": random
                    if d.get(k, "random" if k == "start" else None) != v:
                        config_error(f"suspension.runs.{sysname}", f"{f} was made at {k} {d.get(k)}, this "
                                     f"preset has {v}: not like with like (use source: run)")
                made = sorted((r.get("start", "random"), int(r["seed"])) for r in d.get("provenance", []))
                if made != sorted(runs):
                    config_error(f"suspension.runs.{sysname}", f"{f} combines the runs (start, seed) {made}, "
                                 f"this preset has {sorted(runs)} for X_f {fmt(x)} (suspension.seeds and "
                                 "start, or their override)")
                if len(starts) > 1 and d.get("burn_in") != suspension_setting(sysname, x, "burn_in", c):
                    config_error(f"suspension.runs.{sysname}", f"{f} was made with burn-in {d.get('burn_in')}, "
                                 f"this preset has {suspension_setting(sysname, x, 'burn_in', c)} for X_f {fmt(x)}")


_check_config(config)

# ---- look-ups ----
CA = {sp: config["species"][sp]["ca"] for sp in SPECIES}
CA_BY_NAME = {fmt(v): v for v in CA.values()}
HEIGHTS = [fmt(y) for y in config["migrate"]["heights"]]
OFFSETS = [fmt(d) for d in config["collide"]["offsets"]]
XF = [fmt(x) for x in config["xf"]]
SYSTEMS = list(config["systems"])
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
    xf=_alt(XF + [fmt(x) for xs in config["suspension"]["runs"].values() for x in xs]),
    r=r"[0-9]+",
    seed=r"[0-9]+",
    run=r"((random|stratified|balanced|inverted)_)?s[0-9]+",
    upto=r"[0-9.]+",


def shape_of(sp):
    return f"results/shapes/Ca{fmt(CA[sp])}.vtu"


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


def tables_for(xf, case):
    """The tables an (X_f, case) point reads (hmc.model.required_species)."""
    sps = required_species(float(xf), case)
    return [f"{TABLES}/{contract.MIGRATION.filename(s)}" for s in sps] + [
        f"{TABLES}/{contract.COLLISION.filename(a + b)}" for a in sps for b in sps
    ]


def hmc_seed(system, case, xf, r):
    """Independent, reproducible seed per HMC job (config hmc.seed + a stable hash of the point)."""
    return config["hmc"]["seed"] * 1_000_003 + zlib.crc32(f"{system}/{case}/{xf}/{r}".encode()) % 1_000_003


def all_tables():
    return [f"{TABLES}/{t}" for t in _table_names()]


# ---- bie rules: options of one job ----
def migrate_geometry_options():
    """--geometry/--confinement/--slit-method of `python -m bie migrate` for migrate.geometry."""
    if config["migrate"]["geometry"] == "slit":
        return (f"--geometry slit --confinement {config['confinement']} "
                f"--slit-method {config['migrate']['slit_method']}")
    return "--geometry wall"


def bie_options(stage, *path):
    """Solver options of one bie job: bie defaults, then the stage's per-job overrides."""
    return (
        f"--nsub {setting(stage, 'nsub', *path)} --dt-factor {setting(stage, 'dt_factor', *path)} "
        f"--scheme {config['bie']['scheme']} --order {config['bie']['order']} "
        f"--bending {config['bie']['bending']}"
    )


def stage_options(stage, keys, *path):
    """--key value for each of the stage's run settings that is set (per-job overrides applied)."""
    return " ".join(
        f"--{k.replace('_', '-')} {setting(stage, k, *path)}" for k in keys if setting(stage, k, *path) is not None
    )


def collide_options(w):
    """Everything of one `python -m bie collide` job but its files and threads."""
    return (
        f"--ca {CA[w.pair[0]]} {CA[w.pair[1]]} --offset {w.d} "
        f"{stage_options('collide', ('x0', 'x_end', 'far_gap'), w.pair, w.d)} {bie_options('collide', w.pair, w.d)}"
    )


# ---- hmc rules: the options of `python -m hmc run|master` (hmc/cli.py) but --tables/--threads/--out ----
def calibration_of(w):
    """The calibration JSON a system's model reads (systems.<name>.parameters: calibrated)."""
    if config["systems"][w.system]["parameters"] == "calibrated":
        return [f"results/suspension/{w.system}/calibration.json"]
    return []


def model_parameters(w):
    """--n0/--xi of the preset, or --calibration with the B runs' fit."""
    s = config["systems"][w.system]
    if s["parameters"] == "calibrated":
        return f"--calibration {calibration_of(w)[0]}"
    return f"--n0 {s['n0']} --xi {s['xi']}"


def hmc_point_options(w):
    return (
        f"--xf {float(w.xf)} {model_parameters(w)} --confinement {config['confinement']} "
        f"--case {w.case} --interp {config['hmc']['interp']} --bins {config['hmc']['bins']}"
    )


def hmc_run_options(w):
    h = config["hmc"]
    return (
        f"{hmc_point_options(w)} --np {h['np']} --strain {float(h['strain'])} "
        f"--seed {hmc_seed(w.system, w.case, w.xf, w.r)} --replicas 1 --obs-every {h['obs_every']}"
    )


def master_options(w):
    m = config["master"]
    return f"{hmc_point_options(w)} --cells {m['cells']}" + (f" --np {config['hmc']['np']}" if m["finite_np"] else "")


def tables_folder(w, input):
    """The folder of a job's tables, from its input (results/tables or tables.external)."""
    return os.path.dirname(input[0])


# ---- suspension rules (the B method) ----
SUSPENSION = config["suspension"]


def suspension_segments():
    """The strains at which the jobs of one run end: segment, 2 segment, ..., strain."""
    u = SUSPENSION
    ends, k = [], 1
    while k * u["segment"] < u["strain"] * (1 - 1e-12):
        ends.append(fmt(k * u["segment"]))
        k += 1
    return ends + [fmt(u["strain"])]


def suspension_dir(w):
    return f"results/suspension/{w.system}/xf{w.xf}/{w.run}"


def suspension_previous(w):
    """The marker of the segment before this one (none for the first)."""
    ends = suspension_segments()
    k = ends.index(w.upto)
    return [] if k == 0 else [f"{suspension_dir(w)}/upto{ends[k - 1]}.json"]


def suspension_options(w):
    """Everything of one `python -m bie suspension` job but --strain/--out/--resume/--threads."""
    u = SUSPENSION
    rep = suspension_setting(w.system, w.xf, "repulsion")
    start, seed = run_start_seed(w)
    return (
        f"--ca {CA[contract.STIFF]} {CA[contract.FLOPPY]} --xf {float(w.xf)} --phi {config['systems'][w.system]['phi_v']} "
        f"--n {u['n']} --confinement {config['confinement']} --nsub {u['nsub']} --seed {seed} "
        f"--start {start} "
        f"--dt-factor {suspension_setting(w.system, w.xf, 'dt_factor')} "
        f"--scheme {suspension_setting(w.system, w.xf, 'scheme')} "
        f"--order {config['bie']['order']} --bending {config['bie']['bending']} --record {u['record']} "
        f"--checkpoint-every {u['checkpoint_every']} --repulsion {rep[0]} {rep[1]} "
        f"--slit-tol {u['slit_tol']}"
        # the far part held over a step, where the preset asks for it (off: the default command)
        + (f" --multirate {u['multirate']}" if u.get("multirate", "off") != "off" else "")
        # the stopping rule, where the preset sets one (a stopped run's later segments end at once)
        + "".join(f" --{k.replace('_', '-')} {u[k]}" for k in ("target_error", "decorrelations")
                  if u.get(k) is not None)
    )


def suspension_runtime(w):
    """Minutes of one segment job (config suspension.minutes_per_strain), at least 10."""
    ends = [0.0] + [float(e) for e in suspension_segments()]
    k = ends.index(float(w.upto))
    return max(10, int(math.ceil((ends[k] - ends[k - 1]) * SUSPENSION["minutes_per_strain"])))


def suspension_runs(system, xf):
    """The final markers of every run of one (system, X_f) (:func:`point_runs`)."""
    last = suspension_segments()[-1]
    return [f"results/suspension/{system}/xf{xf}/{run_name(system, xf, st, s)}/upto{last}.json"
            for st, s in point_runs(system, xf)]


# ---- figures: the points each figure draws ----
def figure_records(system, cases, xfs):
    return [
        dict(system=system, case=c, xf=x, hmc=f"results/hmc/{system}/{c}/xf{x}.json",
             master=f"results/master/{system}/{c}/xf{x}.json")
        for c in cases for x in xfs
    ]


def record_files(records):
    return [r[k] for r in records for k in ("hmc", "master")]


# ---- one executing Snakemake per working directory ----
RUN_LOCK = ".snakemake/margination.run.lock"
_run_lock = []


def hold_run_lock():
    """Take an exclusive flock on RUN_LOCK for the life of this process, or stop naming the holder.

    Snakemake >= 9.17 removes the whole .snakemake/locks folder when any run ends (even
    "Nothing to be done"), so its own lock cannot keep a third invocation from running the
    jobs of one in progress.  The kernel drops a flock when its process dies (Ctrl-C,
    kill -9), so this one never needs --unlock.  Called from `onstart` (real runs only:
    not dry runs, and not the per-job processes of a cluster executor, which get --no-hooks).
    """
    Path(RUN_LOCK).parent.mkdir(parents=True, exist_ok=True)
    fh = open(RUN_LOCK, "a+")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.seek(0)
        holder = fh.read().strip() or "another process"
        fh.close()
        raise WorkflowError(
            f"another snakemake run ({holder}) is executing jobs in {os.getcwd()}; wait for it to end "
            f"(one executing run per directory: {RUN_LOCK}, released when that process exits)"
        ) from None
    fh.seek(0)
    fh.truncate()
    fh.write(f"pid {os.getpid()}\n")
    fh.flush()
    _run_lock.append(fh)  # keep the file (and its lock) open until this process exits


# ---- mixtures of species of any size (rules/mixtures.smk; config `mixtures`) ----
MIX = config.get("mixtures")


def _check_mixtures(m, H):
    """What the schema cannot say: names, fractions, heights and the figure's choices."""
    from hmc.tables import check_names

    names = list(m["species"])
    try:
        check_names(names)
    except ValueError as e:
        config_error("mixtures.species", str(e))
    for s, e in m["species"].items():
        if not 2 * e["radius"] < H:
            config_error(f"mixtures.species.{s}.radius", f"{e['radius']} does not fit the slit (H = {H:.4g})")
        hs = m["heights"].get(s)
        if hs is None:
            config_error("mixtures.heights", f"no heights for species {s!r}")
        bad = [y for y in hs if not e["radius"] < y <= H / 2]
        if bad:
            config_error(f"mixtures.heights.{s}", f"{bad} outside (r, H/2] = ({e['radius']:g}, {H / 2:.4g}]")
    extra = sorted(set(m["heights"]) - set(names))
    if extra:
        config_error("mixtures.heights", f"species not declared: {extra}")
    for p, fr in m["points"].items():
        unknown = sorted(set(fr) - set(names))
        if unknown:
            config_error(f"mixtures.points.{p}", f"species not declared: {unknown}")
        if abs(sum(fr.values()) - 1.0) > 1e-9:
            config_error(f"mixtures.points.{p}", f"fractions sum to {sum(fr.values()):.6g}, not 1")
    if ("vary" in m) != ("profile" in m):
        config_error("mixtures", "fig6 needs both vary and profile (or neither: no fig6)")
    if "vary" in m and m["vary"] not in names:
        config_error("mixtures.vary", f"{m['vary']!r} is not a declared species {names}")
    if "profile" in m and m["profile"] not in m["points"]:
        config_error("mixtures.profile", f"{m['profile']!r} is not a mixtures.points entry")


def _b_points(m):
    """mixtures.b's points: name -> the fractions of its B run ({first kind: 1 − X_f, second: X_f},
    its statistics' X_f), checked against mixtures.points where the name is one of them."""
    out = {}
    for p, entry in m.get("b", {}).items():
        where = f"mixtures.b.{p}"
        unknown = sorted(set(entry["species"]) - set(m["species"]))
        if unknown:
            config_error(f"{where}.species", f"species not declared: {unknown}")
        if not Path(entry["stats"]).is_file():
            config_error(f"{where}.stats", f"no file {entry['stats']} (python -m hmc bi-stats makes it)")
        try:
            stats = json.loads(Path(entry["stats"]).read_text())
            xf = float(stats["xf"])
        except (ValueError, KeyError, TypeError) as e:
            config_error(f"{where}.stats", f"{entry['stats']} is not a bi-stats JSON with xf ({e})")
        first, second = entry["species"]
        fr = {first: round(1.0 - xf, 12), second: xf}
        try:
            check_run_species(stats, entry["species"], m["species"], fr, where=f"{where} ({entry['stats']})")
        except (ValueError, KeyError, TypeError) as e:
            config_error(where, str(e))
        if p in m["points"]:
            declared = {s: x for s, x in m["points"][p].items() if x > 0}
            if set(declared) != {s for s, x in fr.items() if x > 0} or any(
                    abs(declared[s] - fr[s]) > 1e-9 for s in declared):
                config_error(where, f"the run's fractions {fr} (X_f {xf:g}) are not mixtures.points.{p}'s {declared}")
        out[p] = fr
    return out


def mix_radius(sp):
    """The rest radius of a declared species (units of a)."""
    return float(MIX_SPECIES[sp]["radius"])


def mix_pair_offsets(a, b):
    """The pair's offsets in units of a: mixtures.offsets times (r_a + r_b)/2."""
    scale = 0.5 * (mix_radius(a) + mix_radius(b))
    return [fmt(d * scale) for d in MIX["offsets"]]


def mix_collide_run(a, b):
    """--x0/--x-end/--far-gap of the pair: collide's settings (units of a for radius-a
    capsules) times the pair's mean radius, so every pair starts at the same relative distance."""
    scale = 0.5 * (mix_radius(a) + mix_radius(b))
    c = config["collide"]
    opts = f"--x0 {fmt(c['x0'] * scale)} --x-end {fmt(c['x_end'] * scale)}"
    return opts + (f" --far-gap {fmt(c['far_gap'] * scale)}" if c.get("far_gap") is not None else "")


def mix_canonical(a, b):
    """(the simulated pair, the capsule whose Δ is the table of a after b)."""
    return ((a, b), 1) if MIX_NAMES.index(a) <= MIX_NAMES.index(b) else ((b, a), 2)


def mix_tables(point):
    """The tables a mixture point reads (its species of fraction > 0)."""
    sps = [s for s, x in MIX_POINTS[point].items() if x > 0]
    return [f"{MIX_TABLES}/{contract.MIGRATION.filename(s)}" for s in sps] + [
        f"{MIX_TABLES}/{contract.COLLISION.filename(a + b)}" for a in sps for b in sps
    ]


def mix_options(point, xi=None):
    """--fractions/--radii/--n0/--xi of `python -m hmc` for one mixture point (``xi``: instead
    of mixtures.xi)."""
    fr = ",".join(f"{s}={x}" for s, x in MIX_POINTS[point].items())
    radii = ",".join(f"{s}={mix_radius(s)}" for s, x in MIX_POINTS[point].items())
    return (f"--fractions {fr} --radii {radii} --n0 {MIX['n0']} --xi {MIX['xi'] if xi is None else xi} "
            f"--confinement {config['confinement']} --interp {config['hmc']['interp']}")


if MIX:
    MIX_SPECIES = MIX["species"]
    MIX_NAMES = list(MIX_SPECIES)
    MIX_H = contract.slit_width(config["confinement"])
    _check_mixtures(MIX, MIX_H)
    MIX_POINTS = {**MIX["points"], **_b_points(MIX)}   # fig6 draws mixtures.points; fig7 the B points
    MIX_TABLES = "results/mixtures/tables"
    MIX_XI_COMPARE = [fmt(x) for x in MIX.get("xi_compare", [])]
