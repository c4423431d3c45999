"""Raw fixed-N_p HMC against the master equation (prints a table of z-scores).

    python benchmarks/hmc_agreement.py [--np 100 400] [--xf 0.1 0.5 0.9] [--cases A B C] [--strain 1e5]

z = (d-hat_HMC - d-hat_ME) / err_HMC for each species, with the
Richardson-extrapolated master equation as reference and synthetic tables.
Shows the O(1/N_p) finite-particle bias of the HMC (largest for the floppy
species), which the tests remove by extrapolating in 1/N_p.
"""

from __future__ import annotations

import argparse
import tempfile

from hmc import master, sampler
from hmc import synthetic as syn
from hmc import tables as tb
from hmc.model import suspension


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--np", nargs="+", type=int, default=[100, 400])
    p.add_argument("--xf", nargs="+", type=float, default=[0.1, 0.5, 0.9])
    p.add_argument("--cases", nargs="+", default=["A", "B", "C"])
    p.add_argument("--strain", type=float, default=1e5)
    p.add_argument("--threads", type=int, default=2)
    a = p.parse_args()
    T = tb.load_tables(syn.synthetic_tables(tempfile.mkdtemp(prefix="hmc_agree_")), 0.197)
    print("case  X_f   N_p  species  dhat_HMC   err      dhat_ME   z      reliable")
    for case in a.cases:
        for xf in a.xf:
            m = suspension(T, xf, 0.23, case)
            me = master.extrapolated(m, 0.026, 320)
            for n in a.np:
                r = sampler.run(m, 0.026, n, strain=a.strain, seed=3, replicas=a.threads, threads=a.threads,
                                obs_every=5.0)
                for s in m.species:
                    z = (r["dhat"][s] - me["dhat"][s]) / r["dhat_err"][s]
                    print(f"{case:4s} {xf:4.2f} {n:5d}  {s:7s}  {r['dhat'][s]:.5f}  {r['dhat_err'][s]:.5f}  "
                          f"{me['dhat'][s]:.5f}  {z:+6.2f}  {r['error_reliable']}", flush=True)


if __name__ == "__main__":
    main()
