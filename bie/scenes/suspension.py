"""Scene ``suspension``: a capsule suspension in the periodic slit — the paper's "B" simulations.

Bookkeeping.  N capsules of rest radius a = 1 between walls y = 0 and y = H =
2/confinement, periodic in x and z with periods Lx and Lz of aspect A = Lx/Lz (default 1,
a square box); the volume fraction

    φ_v = N (4π/3) a³ / (Lx H Lz)    ⇒    Lz = √(N (4π/3) / (φ_v H A)),  Lx = A Lz,

so N, φ_v and H fix the box's area and A its shape (a finite-size study grows N at fixed
φ_v, or grows one period at fixed N by A).

Species.  A floppy fraction X_f gives N_f = X_f·N floppy capsules and N − N_f
stiff ones; X_f·N must be a whole number (to 1e-9): a fractional count is
refused with the nearest N that works, never rounded silently.  Each species may
have its own rest radius (``radii`` = (r_s, r_f) in units of a; Ca on each capsule's
own radius): the volume fraction is then that of all capsules,
φ_v = Σ_i (4π/3) r_i³ / (Lx H Lz), a capsule's centre lies in [r_i, H − r_i], and two
capsules start at least r_i + r_j + gap apart.  Species of unequal radii are dealt
before the centres are drawn, so only the random start takes them.

Start.  Centres drawn uniformly (seeded, reproducible) in the accessible region
1 + gap ≤ y ≤ H − 1 − gap and anywhere in x and z, a draw kept only if it is at
least 2 + gap from every kept centre (minimum image in x and z); rest spheres,
species assigned at random among the capsules.  A box too full to place N
capsules so is refused (one line, with the φ_v reached).

Stratified start (``start="stratified"``).  A species' mean distance from the
centreline at strain 0 is a mean of a dozen uniform draws (±0.07 in d̂ for 12
capsules) and the capsules keep their layers for hundreds of strain units
(:func:`hmc.suspension_runs.capsule_memory`), so with the random start a run's d̂ of
each species long carries the luck of its start.  The stratified start removes
that (stratified sampling, e.g. Glasserman, *Monte Carlo Methods in Financial
Engineering*, 2003, sec. 4.3): capsule k's height is drawn uniformly in the k-th of
N equal strata of the accessible region (x and z uniform, the same non-overlap
rule, strata placed in random order), and the species are dealt along the
capsules sorted by |y − H/2|: with X_f = p/q in lowest terms, each run of q
consecutive capsules holds p floppy ones at random places in it.  Both species
then start with the same profile to within a block of q strata, and each is
still a random (unbiased) start.

The species are dealt along |y − H/2|, not along y, so the two walls' layers need not start
alike: a run can begin with the stiff capsules of the outer strata mostly at one wall and the
floppy ones at the other (d̂_s − d̂_f of the capsules in each half of the slit,
:func:`hmc.observables.dhat_by_wall`: data/suspension/README.md, "Each wall's layer"), and
that contrast between the walls relaxes over hundreds of strain units.

Balanced start (``start="balanced"``).  The stratified centres with the species dealt the same
way along y instead: each run of q consecutive capsules in height holds p floppy ones, so both
species start with the same profile in y to within a block of q strata, each wall's half of
the slit holds the same share of each species, and the profile in |y − H/2| is the same to
within a block at each wall.

Inverted start (``start="inverted"``).  The stratified centres, with the N_s stiff
capsules the ones nearest the centreline and the floppy ones nearest the walls: the
opposite of the segregation the paper reports (stiff capsules marginate).  Runs from
it and from the other starts bound, from both sides, the strain a run needs before
its statistics no longer depend on where it started.

Run (:class:`SuspensionConfig`, run by :func:`bie.scenes.driver.run` into a run
folder).  The scene is advanced by :class:`bie.solver.Solver`
(automatic dt); every ``record`` strain units the centroid and Taylor D of every
capsule are appended to ``series.csv`` (strain, capsule, species, x, y, z, D; x and z
unwrapped; the run folder's contract is :mod:`margio.runfolder`), every ``checkpoint_every`` strain units (and at the end) the whole
solver state goes atomically to ``checkpoint.npz``; ``Output(resume=True)`` continues from
it and reproduces the uninterrupted run (the series rows written after the
checkpoint are dropped first).  At every record the closest approach between
capsules (nodes of different capsules, minimum image) and to the walls is
measured; one below ``overlap_gap`` stops the run with a GeometryError naming
the capsules and the strain.  A short-range repulsion (:mod:`bie.repulsion`,
default range 0.1a, strength 1) acts between capsules and with both walls; the
number of node pairs and wall contacts in its range is summed in the summary.
``summary.json`` at the end: N, box, φ_v, X_f, steps, dt, wall time, volume
errors, closest approaches.

Stopping rule.  ``strain`` is the longest the run goes; with ``target_error`` or
``decorrelations`` it stops sooner, at the first checkpoint time where every species
has either reached (:func:`convergence`): after the MSER-5 burn-in of the species'
d̂(t), the slow-mode error of d̂ (:func:`margio.timeseries.slow_mode_error`: blocks of
10 times the capsules' own correlation time τ_c) is at most ``target_error`` and holds
at least 8 blocks, or the stationary window spans ``decorrelations`` × τ_c.  The summary
says which (``stopped_by``) and what the run reached (``convergence``).
"""
from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np

from margio.runfolder import CHECKPOINT, SERIES, SERIES_COLUMNS, SUMMARY
from margio.tables import SPECIES as BINARY   # the names of the two capsule kinds (--ca CA_S CA_F)

from ..capsule import Capsule
from ..checkpoint import PeriodicCheckpoint, next_multiple
from ..errors import BieError, BlowUp, GeometryError
from ..flows import SimpleShear
from ..slit import PeriodicSlit
from ..solver import Progress, Solver, Terminated
from .base import Scene
from .driver import Output, RunConfig, SceneRun, check_positive


#: capsule volume (a = 1)
VOLUME = 4.0 * math.pi / 3.0


@dataclasses.dataclass(frozen=True)
class SuspensionBox:
    """The periodic slit box of N capsules at volume fraction φ_v: periods ``lx`` and ``lz``,
    wall distance ``height``."""

    n: int
    phi: float
    confinement: float
    height: float
    lx: float
    lz: float
    volume: float | None = None  # the capsules' total volume (None: n capsules of radius a)

    @property
    def periods(self) -> tuple[float, float]:
        """(Lx, Lz), the periods of the minimum image."""
        return self.lx, self.lz

    @property
    def length(self) -> float:
        """L = Lx = Lz of a square box (a ValueError for another aspect: use ``periods``)."""
        if self.lx != self.lz:
            raise ValueError(f"the box is {self.lx:.4g} × {self.lz:.4g}, not square: use its periods")
        return self.lx

    @property
    def volume_fraction(self) -> float:
        """φ_v recomputed from the box (equals ``phi`` to round-off)."""
        volume = self.n * VOLUME if self.volume is None else self.volume
        return volume / (self.lx * self.height * self.lz)


#: the suspension's multirate settings (:class:`SuspensionConfig`)
MULTIRATE = ("off", "far", "others")


def suspension_box(n: int, phi: float, confinement: float, aspect: float = 1.0,
                   volume: float | None = None) -> SuspensionBox:
    """Box of ``n`` capsules at volume fraction ``phi`` in the slit of 2a/H = ``confinement``,
    its periods of ratio Lx/Lz = ``aspect``; ``volume``: the capsules' total volume (default
    ``n`` capsules of radius a)."""
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise ValueError(f"the suspension needs N ≥ 1 capsules, got {n!r}")
    if not (np.isfinite(phi) and 0 < phi < 0.5):
        raise ValueError(f"volume fraction φ_v must be in (0, 0.5), got {phi!r}")
    if not (np.isfinite(confinement) and 0 < confinement < 1):
        raise ValueError(f"confinement 2a/H must be in (0, 1), got {confinement!r}")
    if not (np.isfinite(aspect) and aspect > 0):
        raise ValueError(f"box aspect Lx/Lz must be > 0, got {aspect!r}")
    height = 2.0 / confinement
    volume = n * VOLUME if volume is None else float(volume)
    lz = math.sqrt(volume / (phi * height) / aspect)
    lx = aspect * lz
    if min(lx, lz) <= 2.0:
        raise ValueError(f"N = {n} at φ_v = {phi:g} (aspect {aspect:g}) gives a box {lx:.3g} × "
                         f"{lz:.3g} with a period smaller than a capsule (2a): use more capsules, "
                         f"a lower φ_v or an aspect nearer 1")
    return SuspensionBox(int(n), float(phi), float(confinement), height, lx, lz, volume)


def species_counts(n: int, xf: float) -> tuple[int, int]:
    """(stiff, floppy) numbers for a floppy fraction ``xf``; X_f·N must be whole."""
    if not (np.isfinite(xf) and 0 <= xf <= 1):
        raise ValueError(f"X_f must be in [0, 1], got {xf!r}")
    nf = xf * n
    if abs(nf - round(nf)) > 1e-9:
        ok = [m for m in range(max(1, n - 8), n + 9) if abs(xf * m - round(xf * m)) <= 1e-9]
        hint = f"; N = {', '.join(map(str, ok))} would work" if ok else ""
        raise ValueError(f"X_f = {xf:g} of N = {n} capsules is {nf:g} floppy ones, not a whole "
                         f"number (counts are not rounded){hint}")
    return n - int(round(nf)), int(round(nf))


def mixture_box(n: int, xf: float, phi: float, confinement: float, aspect: float = 1.0,
                radii=(1.0, 1.0)) -> SuspensionBox:
    """:func:`suspension_box` of a binary of ``n`` capsules, a fraction ``xf`` of them floppy, of
    rest radii ``radii`` (stiff, floppy; units of a): its capsules' volume sets the box."""
    ns, nf = species_counts(n, xf)
    r = tuple(float(v) for v in radii)
    return suspension_box(n, phi, confinement, aspect, volume=VOLUME * (ns * r[0] ** 3 + nf * r[1] ** 3))


#: the starts of a suspension run (see the module)
STARTS = ("random", "stratified", "balanced", "inverted")


def check_start(start: str) -> None:
    """Refuse a start that is not one of :data:`STARTS`."""
    if start not in STARTS:
        raise ValueError(f"start must be one of {', '.join(STARTS)}, got {start!r}")


def place_centres(box: SuspensionBox, seed: int, gap: float = 0.1,
                  max_draws: int = 200_000, stratified: bool = False, radii=None) -> np.ndarray:
    """Random non-overlapping centres (N, 3), uniform in the accessible region (see module);
    ``stratified``: capsule k's height in the k-th of N equal strata of it; ``radii``: the
    rest radius of each capsule (N,) (default all a; unequal radii: random start only)."""
    if gap < 0:
        raise ValueError(f"placement gap must be ≥ 0, got {gap!r}")
    r = np.ones(box.n) if radii is None else np.asarray(radii, dtype=float)
    if stratified and np.ptp(r) > 0:
        raise ValueError("the stratified and inverted starts are for capsules of one radius: use the "
                         "random start")
    lo, hi = float(r[0]) + gap, box.height - float(r[0]) - gap
    if box.height - 2 * r.max() - 2 * gap < 0:
        raise ValueError(f"slit H = {box.height:.4g} leaves no room for a capsule with gap {gap:g}")
    rng = np.random.default_rng(seed)
    kept = np.empty((box.n, 3))
    k = 0
    dmin2 = (2.0 + gap) ** 2
    lx, lz = box.periods
    # stratified: the strata in a random order (the first capsules, placed in an empty box,
    # would otherwise always be the lowest), capsule k in stratum order[k]
    order = rng.permutation(box.n) if stratified else None
    width = (hi - lo) / box.n
    for _ in range(max_draws):
        if stratified:
            y0 = lo + order[k] * width
            c = rng.uniform([0.0, y0, 0.0], [lx, y0 + width, lz])
        elif radii is None:
            c = rng.uniform([0.0, lo, 0.0], [lx, hi, lz])
        else:
            c = rng.uniform([0.0, r[k] + gap, 0.0], [lx, box.height - r[k] - gap, lz])
        if k:
            d = kept[:k] - c
            d[:, 0] -= lx * np.round(d[:, 0] / lx)
            d[:, 2] -= lz * np.round(d[:, 2] / lz)
            d2 = np.einsum("ij,ij->i", d, d)
            if radii is None:
                if np.min(d2) < dmin2:
                    continue
            elif np.any(d2 < (r[:k] + r[k] + gap) ** 2):
                continue
        kept[k] = c
        k += 1
        if k == box.n:
            return kept
    reached = VOLUME * float((r[:k] ** 3).sum()) / (lx * box.height * lz)
    how = "in height strata" if stratified else "at random"
    raise ValueError(f"φ_v = {box.phi:g} is too large to place N = {box.n} capsules {how} "
                     f"(placed {k}, φ_v {reached:.3g}, after {max_draws} draws): lower φ_v or "
                     f"the gap")


def deal_species(centres: np.ndarray, height: float, nf: int, rng, along: str = "distance") -> np.ndarray:
    """Species (0 stiff, 1 floppy) dealt evenly along |y − H/2| (``along="distance"``, the
    stratified start) or along y (``along="height"``, the balanced start).

    With nf/N = p/q in lowest terms, each run of q consecutive capsules in that order gets p
    floppy ones at places drawn from ``rng``.
    """
    n = centres.shape[0]
    g = math.gcd(n, nf)
    p, q = nf // g, n // g
    if along not in ("distance", "height"):
        raise ValueError(f"deal the species along 'distance' or 'height', got {along!r}")
    key = np.abs(centres[:, 1] - 0.5 * height) if along == "distance" else centres[:, 1]
    rank = np.argsort(key, kind="stable")
    species = np.zeros(n, dtype=int)
    for b in range(g):
        pick = rng.choice(q, size=p, replace=False)
        species[rank[b * q + pick]] = 1
    return species


def inverted_species(centres: np.ndarray, height: float, nf: int) -> np.ndarray:
    """Species (0 stiff, 1 floppy) of the inverted start: the N − nf capsules nearest the
    centreline stiff, the nf nearest the walls floppy."""
    rank = np.argsort(np.abs(centres[:, 1] - 0.5 * height), kind="stable")
    species = np.ones(centres.shape[0], dtype=int)
    species[rank[:centres.shape[0] - nf]] = 0
    return species


def suspension_scene(cas: tuple[float, float], xf: float, phi: float, n: int,
                     confinement: float = 0.197, nsub: int = 2, seed: int = 1,
                     gap: float = 0.1, bending: float = 0.0, slit_tol: float = 1e-4,
                     quadrature=None, repulsion: tuple[float, float] | None = None,
                     start: str = "random", aspect: float = 1.0, radii=(1.0, 1.0)):
    """The suspension at its start: (scene, box, species) with species 0 stiff, 1 floppy.

    ``cas`` = (Ca_s, Ca_f) and ``radii`` = (r_s, r_f), the species' rest radii (units of a;
    unequal radii: the random start only).  ``start``: "random", "stratified", "balanced" or
    "inverted" (see the module); ``aspect``: the box's Lx/Lz.  Walls y = 0 at rest and y = H moving at γ̇H, so the
    undisturbed flow is u∞ = y x̂ (:class:`bie.flows.SimpleShear`).  ``repulsion``:
    (range d0, strength ε) of :class:`bie.repulsion.Repulsion` between capsules and
    with both walls, or None.
    """
    ns, nf = species_counts(n, xf)
    radii = tuple(float(r) for r in radii)
    box = mixture_box(n, xf, phi, confinement, aspect, radii)
    check_start(start)
    if radii[0] != radii[1] and start != "random":
        raise ValueError(f"start {start!r} is for species of one radius; radii {radii} need the random start")

    def shuffled():
        species = np.array([0] * ns + [1] * nf)
        np.random.default_rng(seed + 1).shuffle(species)
        return species

    if radii[0] != radii[1]:
        # the species first: the placement needs each capsule's radius
        species = shuffled()
        centres = place_centres(box, seed, gap, radii=np.array(radii)[species])
    else:
        one = None if radii[0] == 1.0 else np.full(n, radii[0])
        centres = place_centres(box, seed, gap, stratified=start != "random", radii=one)
        if start in ("stratified", "balanced"):
            species = deal_species(centres, box.height, nf, np.random.default_rng(seed + 1),
                                   along="distance" if start == "stratified" else "height")
        elif start == "inverted":
            species = inverted_species(centres, box.height, nf)
        else:
            species = shuffled()
    caps = [Capsule.sphere(nsub, cas[s], tuple(c), bending, radius=radii[s]) for s, c in zip(species, centres)]
    import numba

    # the FFTs of the grid solve and the gather on as many threads as the kernels; α by the
    # default rule (from the mean density it would gain nothing: SlitSettings.for_tolerance)
    green = PeriodicSlit(box.lx, box.height, box.lz, tol=slit_tol,
                         workers=numba.get_num_threads())
    rep = None
    if repulsion is not None:
        from ..repulsion import Repulsion

        rep = Repulsion(repulsion[0], repulsion[1], walls=(0.0, box.height), period=box.periods)
    return Scene(caps, SimpleShear(), green, quadrature, repulsion=rep), box, species


# ------------------------------------------------------------------------------ the run
def closest_approach(xs, length):
    """(gap, i, j): the smallest node distance between two different capsules (minimum
    image in x and z with ``length`` = Lx = Lz or (Lx, Lz)), with the capsules; (inf, −1, −1)
    for one capsule."""
    from ..repulsion import minimum_image, node_tree

    if len(xs) < 2:
        return math.inf, -1, -1
    pts = np.concatenate(xs)
    owner = np.repeat(np.arange(len(xs)), [len(x) for x in xs])
    tree = node_tree(pts, length)
    # all node pairs within r (exact), r doubled until two capsules' nodes are among them
    r = 0.25
    while True:
        pairs = tree.query_pairs(r, output_type="ndarray")
        if pairs.size:
            pairs = pairs[owner[pairs[:, 0]] != owner[pairs[:, 1]]]
        if pairs.size or r > 2 * float(np.max(length)) + 2 * float(np.ptp(pts[:, 1])):
            break
        r *= 2.0
    d = np.linalg.norm(minimum_image(pts[pairs[:, 0]] - pts[pairs[:, 1]], length), axis=1)
    m = int(np.argmin(d))
    return float(d[m]), int(owner[pairs[m, 0]]), int(owner[pairs[m, 1]])


def convergence(t, y, species, height) -> dict:
    """What a run's series has reached, per species (the stopping rule's measures).

    Parameters
    ----------
    t : (T,) strains of the records; y : (T, N) centre heights; species : (N,) 0 stiff, 1 floppy
    height : the slit width H

    Returns
    -------
    dict with ``burn_strain`` (MSER-5 on every species' d̂(t)), ``memory`` (the capsules'
    layer memory over the window, :func:`margio.timeseries.member_memory`) and its limit
    ``memory_limit`` = 3/√N, and per species key ("s", "f")
    ``dhat``, ``err`` (the slow-mode error of d̂ over the window after the burn-in),
    ``blocks`` (slow-mode blocks the window holds), ``reliable`` (≥ 8 of them), ``tau_capsule``
    (strain: the capsules' median correlation time) and ``decorrelations`` (the window over
    τ_c); ``{}`` per species while the window holds fewer than 8 records.
    """
    from margio.timeseries import member_memory, mser, slow_mode_error

    t, y, sp = np.asarray(t, float), np.asarray(y, float), np.asarray(species, int)
    kinds = np.unique(sp)
    member = 2.0 * np.abs(y - 0.5 * height) / height        # each capsule's |y − H/2|/(H/2)
    dhat_t = np.stack([member[:, sp == k].mean(axis=1) for k in kinds], axis=1)
    d = mser(dhat_t) if t.size >= 8 else 0
    every = float(np.mean(np.diff(t))) if t.size > 1 else 0.0
    memory = member_memory(member[d:])
    out = {"burn_strain": float(t[d] - t[0]) if t.size else 0.0,
           "memory": memory if math.isfinite(memory) else None, "memory_limit": 3.0 / math.sqrt(sp.size)}
    for k in kinds:
        key = BINARY[int(k)]
        window = member[d:, sp == k]
        if window.shape[0] < 8:
            out[key] = {}
            continue
        e = slow_mode_error(window)
        tau = e["tau_members"] * every
        reached = {"dhat": e["mean"], "err": e["err"], "blocks": e["n_blocks"],
                   "reliable": e["reliable"], "tau_capsule": tau,
                   "decorrelations": window.shape[0] * every / tau if tau > 0 else math.nan}
        # a window without variation (capsules that never move) has no correlation time:
        # its measures are None, and the rule does not stop on them
        if not all(math.isfinite(reached[m]) for m in ("err", "tau_capsule", "decorrelations")):
            reached = {m: None for m in reached}
        out[key] = reached
    return out


def converged(reached: dict, target_error: float | None, decorrelations: float | None) -> str | None:
    """The stopping rule's reason to stop on :func:`convergence`'s ``reached``, or None: every
    species' slow-mode error ≤ ``target_error`` over ≥ 8 blocks, or its window ≥
    ``decorrelations`` capsule correlation times — and in either case the capsules do not keep
    their layers (memory ≤ its limit: a memory the start fixed is no slow mode in time, and no
    correlation time shows it)."""
    per = [v for k, v in reached.items() if k in BINARY]
    if not per or not all(v and v["err"] is not None for v in per):
        return None
    if reached.get("memory") is None or reached["memory"] > reached["memory_limit"]:
        return None
    if target_error is not None and all(v["reliable"] and v["err"] <= target_error for v in per):
        return f"d-hat error <= {target_error:g} for every species"
    if decorrelations is not None and all(v["decorrelations"] >= decorrelations for v in per):
        return f"every species decorrelated {decorrelations:g} times"
    return None


#: a capsule that fails within this gap (a) of another failed in contact
CONTACT_GAP = 0.3


def contact_advice(xs, i: int, length) -> str:
    """Advice to append to a failure of capsule ``i``: where it was within CONTACT_GAP of
    another capsule, the failure is a fold in contact, which a smaller time step does not
    cure at a coarse mesh (measured: a pure floppy suspension at phi_v 0.12, nsub 2, range
    0.1, failed at the same strain with dt halved; an X_f 0.5 one at range 0.25 folded within
    one strain of the same place with dt halved, the near-field quadrature refined, the
    repulsion's range 0.35 or strength 4, or bending 3e-4 and 1e-3; N 48 X_f 0.5 ones folded
    the same capsule within 0.25 strain with rk2 in place of rkc4 and with the slit's field at
    every stage: ``python -m benchmarks suspension fold-remedies``); else ""."""
    if len(xs) < 2 or not 0 <= i < len(xs):
        return ""
    best = (math.inf, -1)
    for j, x in enumerate(xs):
        if j != i:
            gap, _, _ = closest_approach([xs[i], x], length)
            best = min(best, (gap, j))
    gap, j = best
    if gap > CONTACT_GAP:
        return ""
    return (f"; capsule {i} was {gap:.3g} from capsule {j}: a fold in contact, which a smaller time "
            f"step does not cure at this mesh; a longer-range --repulsion makes it rarer (range "
            f"0.25 against 0.1: data/suspension/README.md) but does not prevent it, nor do a finer "
            f"near-field quadrature or a bending modulus up to 1e-3 "
            f"(data/benchmarks/fold_remedies_s5.csv), nor rk2 in place of rkc4 or the slit's field "
            f"at every stage (fold_remedies_n48.csv); a finer --nsub is the usual remedy (not yet "
            f"measured here: nsub 3 costs ~30×)")


def _wall_gap(xs, height):
    gaps = [min(float(x[:, 1].min()), height - float(x[:, 1].max())) for x in xs]
    i = int(np.argmin(gaps))
    return gaps[i], i


@dataclasses.dataclass(frozen=True, kw_only=True)
class SuspensionConfig(RunConfig):
    """A suspension of two species of capsules in the periodic slit, run to ``strain``.

    Parameters
    ----------
    ca : (float, float)
        Capillary numbers (Ca_s, Ca_f) of the stiff and the floppy species (> 0). Required.
    xf : float
        Floppy fraction X_f in [0, 1]; X_f·N must be a whole number. Required.
    radii : (float, float)
        Rest radii (r_s, r_f) of the two species in units of a (> 0); each Ca is on its own
        capsule's radius.  Unequal radii need the random start.  Default (1, 1).
    phi : float
        Volume fraction φ_v in (0, 0.5). Required.
    n : int
        Number of capsules N (≥ 1). Required.
    strain : float
        Strain γ̇t to run to (> 0; a resumed run may go further). Required.
    confinement : float
        2a/H, in (0, 1). Default 0.197.
    seed : int
        Seed of the start. Default 1.
    start : str
        ``"random"``, ``"stratified"`` or ``"inverted"`` (see the module). Default ``"random"``.
    aspect : float
        The box's Lx/Lz (> 0); its area Lx·Lz is fixed by N, φ_v and H. Default 1 (square).
    record : float
        Strain between rows of the series (> 0). Default 0.5.
    checkpoint_every : float
        Strain between checkpoints, a task of its own (> 0). Default 10.
    slit_tol : float
        Relative accuracy of the slit's Green's function. Default 1e-4.
    overlap_gap : float
        A closest approach between capsules, or to a wall, below this gap (in a) fails
        the run. Default 0.02.
    repulsion : (float, float) or None
        Range d0 (in a) and strength ε of :class:`bie.repulsion.Repulsion` between
        capsules and with both walls; None: none. Default (0.1, 1.0).
    snapshot_every : float or None
        Strain between ParaView snapshots of all surfaces (``snapshots.pvd`` in the run
        folder, point data ``capsule`` and ``species``); None: none. Default None.
    target_error : float or None
        Stop, at a checkpoint time before ``strain``, once every species' d̂ error (the
        slow-mode error, over ≥ 8 blocks) is at most this (see the module). Default None.
    decorrelations : float or None
        Stop, at a checkpoint time before ``strain``, once every species' stationary window
        spans this many capsule correlation times (see the module). Default None.
    multirate : str
        ``"off"``: the slit's Green's function in full at every stage; ``"far"``: its global
        part once per time step less the free-space smooth flow of each capsule's own and near
        partners' forces, which every stage sums afresh (:class:`bie.slit.PeriodicSlit`,
        ``held_part="far"``). Like the scheme, a resumed run may change it. Default ``"off"``.
    nsub, bending, dt, dt_factor, scheme, quadrature
        The mesh, membrane and time stepping of :class:`bie.scenes.driver.RunConfig`; a
        resumed run may change the time step and the scheme.
    """

    ca: tuple[float, float]
    xf: float
    phi: float
    n: int
    strain: float
    confinement: float = 0.197
    seed: int = 1
    start: str = "random"
    aspect: float = 1.0
    record: float = 0.5
    checkpoint_every: float = 10.0
    slit_tol: float = 1e-4
    overlap_gap: float = 0.02
    repulsion: tuple[float, float] | None = (0.1, 1.0)
    snapshot_every: float | None = None
    target_error: float | None = None
    decorrelations: float | None = None
    radii: tuple[float, float] = (1.0, 1.0)
    multirate: str = "off"

    def __post_init__(self):
        self._set(ca=tuple(self.ca), radii=tuple(float(r) for r in self.radii),
                  repulsion=None if self.repulsion is None else tuple(self.repulsion))
        check_positive("strain", self.strain)
        if not (self.record > 0 and self.checkpoint_every > 0):
            raise ValueError("record and checkpoint_every must be > 0")
        for name in ("snapshot_every", "target_error", "decorrelations"):
            v = getattr(self, name)
            if v is not None and not v > 0:
                raise ValueError(f"{name} must be > 0, got {v!r}")
        if len(self.ca) != 2:
            raise ValueError(f"a suspension has two species: ca {self.ca!r}")
        for name, ca in zip(("Ca_s", "Ca_f"), self.ca):
            check_positive(name, ca)
        if len(self.radii) != 2:
            raise ValueError(f"a suspension has two species: radii {self.radii!r}")
        for name, r in zip(("r_s", "r_f"), self.radii):
            check_positive(name, r)
        mixture_box(self.n, self.xf, self.phi, self.confinement, self.aspect, self.radii)
        check_start(self.start)
        if self.multirate not in MULTIRATE:
            raise ValueError(f"multirate must be one of {', '.join(MULTIRATE)}, got {self.multirate!r}")
        if self.radii[0] != self.radii[1] and self.start != "random":
            raise ValueError(f"start {self.start!r} is for species of one radius; radii {self.radii} "
                             f"need the random start")
        super().__post_init__()

    def checkpoint_config(self) -> dict:
        """What a resumed run must share with its checkpoint: the suspension and its start
        (the time step, the scheme and the cadences may change)."""
        return {"ca": [float(c) for c in self.ca], "xf": float(self.xf), "phi": float(self.phi),
                "n": int(self.n), "confinement": float(self.confinement),
                "nsub": int(self.nsub), "seed": int(self.seed), "start": str(self.start),
                "aspect": float(self.aspect),
                "bending": float(self.bending), "slit_tol": float(self.slit_tol),
                "repulsion": None if self.repulsion is None else [float(v) for v in self.repulsion],
                "radii": [float(r) for r in self.radii]}

    @classmethod
    def _decoded(cls, record: dict) -> dict:
        record = super()._decoded(record)
        for key in ("ca", "repulsion", "radii"):
            if record.get(key) is not None:
                record[key] = tuple(record[key])
        return record

    def scene_run(self, out: Output) -> "SuspensionRun":
        return SuspensionRun(self, out)


class SuspensionRun(SceneRun):
    """The suspension in :func:`bie.scenes.driver.run`: a run folder with the series of
    every capsule's centroid and D, the checkpoint and a summary also of a failed run."""

    name = "suspension"
    what = "run configuration"
    writes = frozenset({"folder"})
    summary_at_failure = True

    def check(self) -> None:
        super().check()
        out = self.out.folder
        if out is None:
            raise ValueError("the suspension scene writes a run folder: pass Output(folder=...)")
        if not self.out.resume and out.exists() and any(out.iterdir()):
            raise ValueError(f"{out} exists and is not empty: pass --resume to continue its run, "
                             f"or choose another --out")

    def checkpoint(self) -> PeriodicCheckpoint:
        c = self.config
        return PeriodicCheckpoint(self.out.folder / CHECKPOINT, c.checkpoint_every,
                                  c.checkpoint_config(), self.out.resume, what=self.what,
                                  flag="--resume",
                                  # a checkpoint from before the stratified start was random,
                                  # from before the box's aspect square, from before radii of a
                                  defaults={"start": "random", "aspect": 1.0, "radii": [1.0, 1.0]})

    @property
    def summary_path(self) -> Path:
        return self.out.folder / SUMMARY

    def build(self) -> Solver:
        c = self.config
        self.scene, self.box, self.species = suspension_scene(
            c.ca, c.xf, c.phi, c.n, c.confinement, c.nsub, c.seed, bending=c.bending,
            slit_tol=c.slit_tol, quadrature=c.quadrature, repulsion=c.repulsion, start=c.start,
            aspect=c.aspect, radii=c.radii)
        if c.multirate != "off":
            self.scene.green.hold(c.multirate)
        self.state = {"closest": math.inf, "closest_pair": [-1, -1], "closest_strain": 0.0,
                      "wall": math.inf, "wall_capsule": -1, "t_ckpt": 0.0}
        self.out.folder.mkdir(parents=True, exist_ok=True)
        return c.solver(self.scene)

    def begin(self, solver: Solver, meta: dict) -> None:
        from margio.files import AppendFile, atomic_path, remove_stale_temporaries, write_text
        from margio.runfolder import series_up_to

        series = self.out.folder / SERIES
        if meta:
            self.state.update(meta["state"])
            self.history = list(meta.get("history", []))
            remove_stale_temporaries(series)
            # the rows written after the checkpoint are dropped: the resume writes them again
            with atomic_path(series) as tmp:
                tmp.write_text(series_up_to(series, solver.t))
        else:
            write_text(series, ",".join(SERIES_COLUMNS) + "\n")
            self.history = []
        self.t_start = time.perf_counter()
        # provenance of this session (a long run spans several, perhaps several versions of the code)
        self.session = _session(solver, self.config, self.commit)
        self.history.append(self.session)
        self.fh = AppendFile(series, f"the rows recorded so far are lost (the state is in "
                                     f"{self.out.folder / CHECKPOINT}: restore the series from a "
                                     f"copy and --resume, or start afresh)")
        # the stopping rule looks at the series at checkpoint times (at once on a resume)
        self.next_check = solver.t if meta else next_multiple(solver.t, self.config.checkpoint_every)
        self.reached = None
        self.writer = None
        if self.config.snapshot_every is not None:
            self.writer = _snapshots(self.out.folder / "snapshots.pvd", self.scene.capsules,
                                     self.species, solver.t if meta else None)

    @property
    def every(self) -> float:
        return self.config.record

    @property
    def until(self) -> float:
        return self.config.strain

    @property
    def label(self) -> str:
        c = self.config
        return f"suspension N={c.n} phi={c.phi:g} xf={c.xf:g}"

    def tasks(self) -> list:
        return [] if self.writer is None else [(self.snap, self.config.snapshot_every)]

    def snap(self, s: Solver) -> None:
        self.writer.write(s.t, np.concatenate(s.positions()), self.writer.point_data)

    def start(self, solver: Solver) -> None:
        self.record(solver)
        if self.writer is not None:
            self.snap(solver)

    def record(self, s: Solver) -> None:
        from margio.files import format_number

        state, gap_limit = self.state, self.config.overlap_gap
        xs = s.positions()
        gap, i, j = closest_approach(xs, self.box.periods)
        wall, k = _wall_gap(xs, self.box.height)
        if gap < state["closest"]:
            state.update(closest=gap, closest_pair=[i, j], closest_strain=s.t)
        if wall < state["wall"]:
            state.update(wall=wall, wall_capsule=k)
        if gap < gap_limit:
            raise GeometryError(f"strain {s.t:.4g}: capsules {i} and {j} came within {gap:.3g} "
                                f"(limit {gap_limit:g}); use a finer mesh, a smaller "
                                f"--dt-factor or a stronger --repulsion")
        if wall < gap_limit:
            raise GeometryError(f"strain {s.t:.4g}: capsule {k} came within {wall:.3g} of a wall "
                                f"(limit {gap_limit:g}); use a finer mesh or a smaller "
                                f"--dt-factor")
        species = self.species
        self.fh.write("".join(",".join(format_number(v) for v in
                                       (float(s.t), c, int(species[c]), *map(float, cap.centroid(x)),
                                        float(cap.taylor(x)[0]))) + "\n"
                              for c, (cap, x) in enumerate(zip(s.capsules, xs))))

    def stops(self) -> list:
        c = self.config
        return [] if c.target_error is None and c.decorrelations is None else [self.rule]

    def reach(self) -> dict:
        """:func:`convergence` of the series written so far."""
        from margio.runfolder import read_series

        t, y, species = read_series(self.out.folder / SERIES)
        self.reached = convergence(t, y, species, self.box.height)
        return self.reached

    def rule(self, solver: Solver) -> str | None:
        """The stopping rule (see the module), evaluated at checkpoint times."""
        if solver.t < self.next_check - 1e-9:
            return None
        self.next_check = next_multiple(solver.t, self.config.checkpoint_every)
        return converged(self.reach(), self.config.target_error, self.config.decorrelations)

    def saved(self, solver: Solver) -> dict:
        self.session.update(strain_end=solver.t, wall_s=time.perf_counter() - self.t_start)
        self.state["t_ckpt"] = solver.t
        return {"state": self.state, "history": self.history}

    def progress(self, emit, solver: Solver) -> Progress:
        state = self.state
        return Progress(emit, self.label, self.until,
                        lambda s: f"closest {state['closest']:.3g} wall {state['wall']:.3g}",
                        start=solver.t / self.until)

    def failed(self, solver: Solver, error: BaseException) -> BaseException:
        """A blow-up of a capsule in contact carries the advice of :func:`contact_advice`."""
        advice = (contact_advice(solver.positions(), error.capsule, self.box.periods)
                  if isinstance(error, BlowUp) and error.capsule is not None else "")
        if not advice:
            return error
        return BlowUp(_failure_line(error) + advice, capsule=error.capsule)

    def close(self, solver: Solver) -> None:
        self.fh.close()
        self.session.update(strain_end=solver.t, wall_s=time.perf_counter() - self.t_start)

    def summary(self, solver: Solver, failure: BaseException | None = None) -> dict:
        """``status`` finished, stopped (SIGTERM or Ctrl-C: resumable) or failed (a blow-up,
        an overlap, an error), ``failure`` (the line that says why), the box, the solver's
        statistics, the closest approaches, where the session's time went, the peak memory
        and every session of the run."""
        import resource

        c, box, state, scene = self.config, self.box, self.state, self.scene
        # a kill or Ctrl-C is not a defect of the run: "stopped", and --resume goes on
        stopped = isinstance(failure, (Terminated, KeyboardInterrupt))
        repulsion = c.repulsion
        summary = {
            "scene": "suspension",
            "status": "finished" if failure is None else "stopped" if stopped else "failed",
            "failure": None if failure is None else _failure_line(failure),
            "n": c.n, "ca": list(c.ca), "radii": list(c.radii), "xf": c.xf, "phi": c.phi,
            "phi_box": box.volume_fraction, "confinement": c.confinement,
            "box": [box.lx, box.height, box.lz], "nsub": c.nsub, "seed": c.seed,
            "start": c.start, "aspect": c.aspect, "bending": c.bending, "slit_tol": c.slit_tol,
            "species": self.species.tolist(), **solver.stats(),
            "closest_approach": state["closest"] if math.isfinite(state["closest"]) else None,
            "closest_pair": state["closest_pair"],
            "closest_strain": state["closest_strain"], "min_wall_gap": state["wall"],
            "min_wall_gap_capsule": state["wall_capsule"],
            "repulsion": None if repulsion is None else {"gap": repulsion[0],
                                                         "strength": repulsion[1]},
            "repulsion_events": scene.repulsion_events,
            "slit": repr(scene.green), "wall_s": solver.wall_s,
            "session_wall_s": time.perf_counter() - self.t_start, "resumed": self.out.resume,
            "stopped_by": (solver.stop_reason or "strain") if failure is None else None,
            "target_error": c.target_error, "decorrelations": c.decorrelations,
        }
        # what the series reached (the stopping rule's measures), whether or not the rule is on
        try:
            summary["convergence"] = self.reach()
        except (OSError, ValueError, FloatingPointError):
            summary["convergence"] = None
        # where this session's time went: the slit's parts, the rest (membrane forces,
        # repulsion, volume correction, checks, records, checkpoints) as "other"
        parts = dict(getattr(scene.green, "timings", {}))
        parts["other"] = max(0.0, summary["session_wall_s"] - sum(parts.values()))
        summary["session_time_parts_s"] = parts
        # the process's peak resident memory (Linux reports KiB)
        summary["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        # every session of the run: strain range, time step policy, threads, code version
        summary["sessions"] = self.history
        return summary


def _failure_line(error: BaseException) -> str:
    """The summary's line for the error that ended a run."""
    return str(error) if isinstance(error, BieError) else f"{type(error).__name__}: {error}"


def _session(solver, config, commit) -> dict:
    """Provenance of one session of a run (appended to the checkpoint's history)."""
    import datetime

    import numba

    from .. import __version__

    return {"strain_start": float(solver.t), "strain_end": float(solver.t), "dt": config.dt,
            "dt_factor": None if config.dt is not None else config.dt_factor,
            "scheme": config.scheme, "multirate": config.multirate, "threads": numba.get_num_threads(),
            "version": __version__,
            "commit": commit or None,
            "started": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "wall_s": 0.0}


def _snapshots(path, capsules, species, resume_t):
    """A SeriesWriter of all surfaces; on resume, the existing entries up to ``resume_t``."""
    import xml.etree.ElementTree as ET

    from ..mesh import Mesh, SeriesWriter

    offs = np.cumsum([0] + [c.x.shape[0] for c in capsules])
    both = Mesh(np.concatenate([c.x for c in capsules]),
                np.concatenate([c.faces + o for c, o in zip(capsules, offs)]))
    writer = SeriesWriter(path, both)
    writer.point_data = {
        "capsule": np.repeat(np.arange(len(capsules)), np.diff(offs)).astype(float),
        "species": np.repeat(np.asarray(species, float), np.diff(offs))}
    if resume_t is not None and path.exists():
        writer.entries = [(float(e.get("timestep")), e.get("file"))
                          for e in ET.parse(path).iter("DataSet")
                          if float(e.get("timestep")) <= resume_t + 1e-9]
    return writer
