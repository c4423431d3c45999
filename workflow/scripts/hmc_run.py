"""One HMC replica (rule hmc) or one master-equation solution (rule master) at one
(system, case, X_f): the `python -m hmc run|master` command line, run in-process
(hmc.cli.execute, exactly its options and JSON), with progress lines in the job's log."""
import os

from _wf import Log, limit_threads, write_json

sm = snakemake  # noqa: F821 (injected by Snakemake)
limit_threads(sm.threads)
w = sm.wildcards
cmd = "run" if sm.rule == "hmc" else "master"
name = f"{sm.rule} {w.system}/{w.case}/xf{w.xf}" + (f"/r{w.r}" if cmd == "run" else "")
log = Log(sm.log[0], name).redirect_stderr()

from hmc import cli  # noqa: E402

argv = [cmd] + [str(a) for a in sm.params.argv] + ["--threads", str(sm.threads), "--out", sm.output[0]]
log("python -m hmc " + " ".join(argv))
args = cli.parser().parse_args(argv)
if cmd == "run":
    log(f"strain 0/{args.strain:g} started (one replica, N_p={args.np_}, seed {args.seed})")
out = cli.execute(args)
dh = " ".join(f"dhat_{a}={out['dhat'][a]:.4f}±{out['dhat_err'][a]:.4f}" for a in out["species"])
if cmd == "run":
    log(f"strain {out['strain']:g}/{args.strain:g} reached: {dh}; {out['collisions']} collisions, burn-in "
        f"{max(out['burn_in']['strain']):g}, wall events {out['wall_events']['total']}", 1, 1)
else:
    log(f"steady after {out['steps']} steps (pseudo-strain {out['pseudo_time']:.3g}, residual "
        f"{out['residual']:.2g}, {out['cells']} cells): {dh}", 1, 1)
out.update(system=w.system, **({"replica": int(w.r)} if cmd == "run" else {}))
write_json(sm.output[0], out)
log(f"wrote {os.path.basename(sm.output[0])}")
