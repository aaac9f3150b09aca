"""A/B of the heel-strike heading turn and its lattice scan move (heading_scan.py beside it; in problems/track/ until session 11) on the
evaluation's video cases (run_case exactly as the video cases: AW, 100 p, no look-ahead, 1 sweep/stage), first
N frames. The prior's and the moves' code are patched here (track-kp's files are untouched): on a heel-strike
frame the torso_up row gets the extra turn sd in the prior's draw and in the moves' density, and (scan=1) each
struck particle takes one heading_scan.scan_move after the Metropolis sweeps of every annealing stage.
Usage: turn_ab.py OUT.json FRAMES SEED TURN_DEG SCAN(0/1) -- CLIP ..."""
import dataclasses, json, os, sys, time
import numpy as np
import problems.track.moves as M
from heading_scan import scan_move, strike_rows, widen_strike_rows
from problems.track.priors.state import DOF
from problems.track.priors.walker_prior import WalkerPrior
from problems.track.evaluation import make_clip, run_case
from problems.track.pipeline import ANNEALING

out, frames, seed, turn_deg, scan = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]), int(sys.argv[5])
clips = sys.argv[sys.argv.index('--') + 1:]
turn = np.deg2rad(turn_deg)
orig_ct, orig_sd, orig_mv = WalkerPrior.couple_torso, WalkerPrior._sample_dofs, M.WalkerMoves.__call__
stats = {"scan_accept": [], "struck": 0}


def couple_torso(self, arrays, heading):
    out = orig_ct(self, arrays, heading)
    rows = getattr(self, "_strike", None)
    return out if rows is None else widen_strike_rows(out, rows, turn, self.dt)


def sample_dofs(self, state, x, stance_left, rng):
    self._strike = (stance_left != state.stance_left) & ~state.fallen
    try:
        return orig_sd(self, state, x, stance_left, rng)
    finally:
        self._strike = None


def moves_call(self, before, state, log_g, beta, n_sweeps, likelihood, rng, residuals=None):
    rows = strike_rows(before, state)
    self.prior._strike = rows
    try:
        new, log_g, rate = orig_mv(self, before, state, log_g, beta, n_sweeps, likelihood, rng, residuals=residuals)
    finally:
        self.prior._strike = None
    idx = np.nonzero(rows & ~new.fallen)[0]
    if scan and idx.size:
        nq = self.prior.stepper.n_q
        wx = new.x.copy(); wx[:, :nq] -= new.angle_drift
        arrays = widen_strike_rows(orig_ct(self.prior, self.prior.dof_arrays(wx, new.stance_left), before.heading),
                                   rows, turn, self.prior.dt)
        trans = M.transition(arrays, before.psi, before.psi_prev, self.prior.dt)
        up = DOF["torso_up"]
        new, log_g, acc = scan_move(self.prior, new, idx, trans.base[idx, up], trans.scale[idx, up], log_g, beta,
                                    likelihood, rng)
        stats["scan_accept"].append(acc); stats["struck"] += int(idx.size)
    return new, log_g, rate


WalkerPrior.couple_torso, WalkerPrior._sample_dofs, M.WalkerMoves.__call__ = couple_torso, sample_dofs, moves_call
res = json.load(open(out)) if os.path.exists(out) else {}
for c in clips:
    t = time.time(); stats["scan_accept"].clear(); stats["struck"] = 0
    r = run_case(make_clip(c), "video", "anthropomorphic", 100, seed, tau=-1,
                 annealing=dataclasses.replace(ANNEALING, moves=1), n_frames=frames)
    key = f"{c} s{seed} frames{frames} turn{turn_deg:g}deg scan{scan}"
    res[key] = {"abs": r["abs_mm"], "rel": r["rel_mm"], "status": r["status"], "lost_at_frame": r["lost_at_frame"],
                "s": time.time() - t, "scan_accept_mean": float(np.mean(stats["scan_accept"])) if stats["scan_accept"] else None,
                "scan_moves": len(stats["scan_accept"]), "scanned_particles": stats["struck"],
                "abs_per_frame": r["abs_per_frame"], "rel_per_frame": r["rel_per_frame"],
                "command": "python " + " ".join(sys.argv)}
    print(key, round(r["abs_mm"]), round(r["rel_mm"]), r["status"], round(time.time() - t), res[key]["scan_accept_mean"], flush=True)
    with open(out + ".tmp", "w") as f:
        json.dump(res, f, indent=1)
    os.replace(out + ".tmp", out)
