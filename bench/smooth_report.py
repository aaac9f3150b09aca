"""The Markdown summary of ``python -m bench.smooth``'s JSON (``results/bench/smooth.md``)."""

from __future__ import annotations

REPEATS = 3
"""Each timing of the scaling part is the least of this many calls (used by bench.smooth)."""


def _number(value, fmt: str = ".3g") -> str:
    return "-" if value is None else format(value, fmt)


def markdown(report: dict) -> str:
    """A short Markdown summary of ``report`` (the JSON holds every number)."""
    lines = [f"# Smoother benchmark (`{report.get('command', '')}`)", "",
             "Every number from `results/bench/smooth.json`; wall seconds on this 2-core machine, shared,",
             "with the load average (1 min) at the start and end of each part.", ""]
    whole = report.get("whole_4s_120hz")
    if whole:
        load = whole["load_average_start_end"]
        lines += ["## Whole command: 4 s of the DeepMimic run to 120 Hz", "",
                  f"`{whole['command']}`: **{whole['seconds']:.1f} s** wall, {whole['cpu_seconds']:.1f} s CPU, "
                  + (f"exit code {whole['exit_code']} " if whole["exit_code"] is not None
                     else f"**stopped after {whole['timeout_s']:g} s, unfinished** ")
                  + f"(code {whole['code']}, {whole.get('threads', '?')} thread(s), load {load[0][0]:.1f} -> "
                  f"{load[1][0]:.1f}; target 60 s).", ""]
        lines += [f"    {line}" for line in whole["output"]] + [""]
    scaling = report.get("scaling")
    if scaling and "lengths" in scaling:
        load = scaling["load_average_start_end"]
        lines += ["## One iteration at 120 Hz against the length (DeepMimic walk)", "",
                  f"Code {scaling['code']}, {scaling.get('threads', '?')} thread(s), load {load[0][0]:.1f} -> "
                  f"{load[1][0]:.1f}; least of {REPEATS} calls; OpenBLAS threads: "
                  + (f"{scaling['blas_threads']} (the smoother's limit, `SmoothOptions.blas_threads`)"
                     if scaling.get("blas_threads") else "OpenBLAS's own")
                  + "; from the environment (the last run's): "
                  + (", ".join(f"{k}={v}" for k, v in report.get("blas_threads_env", {}).items() if v) or "none set")
                  + ".", "",
                  "Gradient: with the per-window blocks it shares with the Hessian (the inverse-dynamics Jacobian); "
                  "without the Jacobian: by reverse mode, as a lagged iterate computes it (`Stage(hessian_lag=2)`), "
                  "with its largest difference from the other relative to the gradient's largest entry.", "",
                  "| length | frames | build s (CPU) | gradient s (CPU) | Hessian s (CPU) | gradient without the Jacobian s "
                  "(CPU) | difference |", "|---|---|---|---|---|---|---|"]
        for length, row in scaling["lengths"].items():
            r = row["iteration_120hz"]
            rev = (f"{r['reverse_gradient_s']:.3f} ({r['reverse_gradient_cpu_s']:.3f}) | "
                   f"{r['reverse_gradient_max_relative_difference']:.1e}" if "reverse_gradient_s" in r else "- | -")
            lines.append(f"| {length} s | {r['frames']} | {r['stage_build_s']:.2f} ({r['stage_build_cpu_s']:.2f}) | "
                         f"{r['gradient_s']:.3f} ({r['gradient_cpu_s']:.3f}) | {r['hessian_s']:.3f} ({r['hessian_cpu_s']:.3f}) | "
                         f"{rev} |")
        lines += ["", "| doubling | build | gradient | Hessian | Hessian CPU | gradient without the Jacobian |",
                  "|---|---|---|---|---|---|"]
        for step, r in scaling["per_doubling"].items():
            rev = f"x{r['reverse_gradient_s']:.2f}" if "reverse_gradient_s" in r else "-"
            lines.append(f"| {step} s | x{r['stage_build_s']:.2f} | x{r['gradient_s']:.2f} | x{r['hessian_s']:.2f} | "
                         f"x{r['hessian_cpu_s']:.2f} | {rev} |")
        lines.append("")
    prof = report.get("profile")
    if prof:
        load, tm = prof["load_average_start_end"], prof["ipopt_timers"]
        n = max(prof["iterations"], 1)
        per = lambda key: tm.get(f"t_wall_{key}", 0.0) / n  # noqa: E731
        # the solve's wall time also holds the decrement at its end (one Hessian and LDL^T)
        own = (prof["solve_s"] - sum(tm.get(f"t_wall_{k}", 0.0)
                                     for k in ("nlp_f", "nlp_grad_f", "nlp_hess_l", "callback_fun"))) / n
        lines += ["## Where a 120 Hz stage's time goes (4 s of the DeepMimic run)", "",
                  f"{prof['frames']} frames, code {prof['code']}, {prof.get('threads', '?')} thread(s), OpenBLAS threads "
                  f"{prof.get('blas_threads') or 'its own'}, load "
                  f"{load[0][0]:.1f} -> {load[1][0]:.1f}; stage build {prof['stage_build_s']:.1f} s; "
                  f"{prof['iterations']} Gauss-Newton iterations in {prof['solve_s']:.1f} s ({prof['status']}).", "",
                  f"- per iteration (wall s): Hessian {per('nlp_hess_l'):.2f}, gradient {per('nlp_grad_f'):.2f}"
                  + (" (with the per-window blocks it shares with the Hessian, which then only assembles)"
                     if "exact_blocks_build_s" in prof else "") + ", "
                  f"energy {per('nlp_f'):.2f}, the monitor {per('callback_fun'):.2f}, IPOPT's own (MUMPS, line "
                  f"search; with the end decrement) {own:.2f}",
                  f"- one Gauss-Newton Hessian {prof['hessian_gauss_newton_s']:.2f} s, one exact "
                  f"{prof['hessian_exact_s']:.2f} s, one certificate (exact Hessian + LDL^T) {prof['certificate_s']:.2f} s"
                  + (f"; building the exact blocks (once, at the first certificate) {prof['exact_blocks_build_s']:.1f} s"
                     if "exact_blocks_build_s" in prof else ""), ""]
    solver = report.get("solvers")
    if solver:
        load = solver["load_average_start_end"]
        i, b = solver["ipopt"], solver["lbfgsb"]
        lines += ["## IPOPT against L-BFGS-B (same energy, exact gradient, same start)", "",
                  f"30 Hz stage of the walk, {solver['frames']} frames; code {solver['code']}, "
                  f"{solver.get('threads', '?')} thread(s), "
                  f"load {load[0][0]:.1f} -> {load[1][0]:.1f}.", "",
                  f"- IPOPT: {i['seconds']:.1f} s, {i['iterations']} iterations, energy {i['energy']:.6g}, {i['status']}"
                  + (f" (decrement left {'inf' if i['remaining_decrease'] is None else format(i['remaining_decrease'], '.3g')})"
                     if "remaining_decrease" in i else ""),
                  f"- L-BFGS-B: {b['seconds']:.1f} s, {b['evaluations']} evaluations, lowest energy {b['energy']:.6g}, "
                  f"{b['status']}",
                  f"- target energy (the lower final energy + 1e-4 relative) {solver['target_energy']:.6g}: IPOPT "
                  f"{_number(solver['ipopt_to_target_s'], '.1f')} s, L-BFGS-B {_number(solver['lbfgsb_to_target_s'], '.1f')} s; "
                  f"ratio {_number(solver['ratio_lbfgsb_over_ipopt'], '.1f')}"
                  + (f" (lower bound {solver['ratio_lower_bound']:.1f}: L-BFGS-B did not reach it)"
                     if solver.get("ratio_lower_bound") else ""), ""]
    return "\n".join(lines)
