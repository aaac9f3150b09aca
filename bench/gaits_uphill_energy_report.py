"""The report (markdown) of ``bench.gaits_uphill_energy``: the committed table's energy per
step by slope, the relaxed-bound optima's budgets (totals and per phase) and the
feasibility rows, from the report dict that bench writes as JSON."""

from __future__ import annotations


def point_key(point) -> str:
    """The store key of a point (km/h, m, deg), e.g. '5_0.8_+4.3'."""
    return f"{point[0]:g}_{point[1]:g}_{point[2]:+g}"


def markdown(report: dict) -> str:
    lines = ["# Kneed Walker uphill: where a stride's energy comes from", "",
             "`python -m bench.gaits_uphill_energy` (see its docstring). Energies in J/kg per step (positive: put in).",
             ""]
    if report.get("table"):
        lines += ["## The committed KW table (gains >= 0): energy per step by slope (medians)", "",
                  "| slope deg | gaits | climb | torso | stance knee | swing knee | hip | impulse | collision | "
                  "knee strikes | impulse share of cost | max residual |", "|---" * 12 + "|"]
        for slope, r in report["table"]["by_slope"].items():
            lines.append(f"| {slope} | {r['gaits']} | {r['climb']:.3f} | {r['torso']:.3f} | {r['stance knee']:.3f} | "
                         f"{r['swing knee']:.3f} | {r['hip']:.3f} | {r['impulse']:.3f} | {r['collision']:.3f} | "
                         f"{r['limit_strikes']:.3f} | {r['impulse_cost_share']:.0%} | {r['max_residual']:.1e} |")
        lines.append("")
        for point, b in report["table"].get("bent_contact", {}).items():
            lines.append(f"- bent-contact {point} (knee bent {b['knee_at_contact_deg']:.1f} deg at contact): "
                         "stance knee "
                         + " / ".join(f"{v:+.3f}" for v in b["stance_knee"]) + f" J/kg in phases 0/1/2, knee strike "
                         f"{b['knee_strikes']:+.3f}, climb {b['climb']:+.3f}")
        lines.append("")
    if report.get("bounded"):
        lines += ["## Strike-release from the committed 5 km/h 0.7 m +2.15 deg optimum up in slope (gains >= 0)", "",
                  "| slope | IPOPT, its | cost | judge | torso | stance knee | impulse | collision | climb | "
                  "impulse share of cost | lean deg | phi0K2, kK2 |", "|---" * 12 + "|"]
        for b in report["bounded"]:
            a = b["budget"]
            t = a["totals"]
            lines.append(f"| {b['point'][2]:+g} | {b['ipopt_status']}, {b['iterations']} | {b['cost']:.4f} | "
                         f"{b['judge']} | {t['torso_spring'] + t['torso_damper']:.3f} | "
                         f"{t['stance_knee_spring'] + t['stance_knee_damper']:.3f} | {a['impulse']:.3f} | "
                         f"{a['collision']:.3f} | {a['climb']:.3f} | "
                         f"{a['cost']['impulse'] / sum(a['cost'].values()):.0%} | "
                         f"{b['torso_lean_deg']:.1f} | {b['controls']['phi0K2']:.3g}, {b['controls']['kK2']:.3g} |")
        lines.append("")
    if report.get("free"):
        lines += ["## The committed free-family gaits (knees never locked, gains >= 0): simulated strides", "",
                  "| gait | cost | stance knee start/end rad | torso | stance knee | swing knee | impulse | "
                  "collision | "
                  "climb | kTo, phi0To | residual |", "|---" * 11 + "|"]
        for name, f in report["free"].items():
            t = f["totals"]
            lines.append(f"| {name} | {f['cost']:.4f} | "
                         f"{f['stance_knee_start_rad']:.3f}/{f['stance_knee_end_rad']:.3f} | "
                         f"{t['torso_spring'] + t['torso_damper']:.3f} | "
                         f"{t['stance_knee_spring'] + t['stance_knee_damper']:.3f} | "
                         f"{t['swing_knee_spring'] + t['swing_knee_damper']:.3f} | {f['impulse']:.3f} | "
                         f"{f['collision']:.3f} | {f['climb']:.3f} | {f['controls']['kTo']:.3g}, "
                         f"{f['controls']['phi0To']:.3g} | {f['residual']:.1e} |")
        lines.append("")
    audit = report.get("audit", {})
    if audit:
        terms = list(next(iter(audit.values()))["transcription"]["totals"])
        judged = {point_key(r["point"]): r.get("judge", {}).get("status", "-") for r in report.get("optima", [])
                  if "point" in r}
        lines += ["## Energy budget of the relaxed-bounds optima (their transcribed steps)", "",
                  "Per step, J/kg; knee strikes: the bent stance knee striking its limit (4.6); residual: quadrature "
                  "and "
                  "defect error of the balance. judge: the re-simulation's verdict (these optima fail it: the exact "
                  "flow from their x0 takes other events).", "",
                  "| km/h_m_deg | judge | " + " | ".join(terms) + " | impulse | collision | knee strikes | climb |"
                  " residual |", "|---" * (len(terms) + 7) + "|"]
        for key, entry in audit.items():
            a = entry["transcription"]
            lines.append(f"| {key} | {judged.get(key, '-')} | " + " | ".join(f"{v:.4f}" for v in a["totals"].values())
                         + f" | {a['impulse']:.4f} | {a['collision']:.4f} | {a['limit_strikes']:.4f} | "
                           f"{a['climb']:.4f} | {a['residual']:.1e} |")
        lines += ["", "Per phase (stance knee free / locked / free) of the same steps, the works of the stance knee "
                      "spring and damper and the torso spring, J/kg:", "",
                  "| km/h_m_deg | phase 0 (bent knee extends) | phase 1 (locked) | phase 2 (released) |",
                  "|---|---|---|---|"]
        for key, entry in audit.items():
            cells = [f"kK1 {ph['work']['stance_knee_spring']:+.3f}, dK1 {ph['work']['stance_knee_damper']:+.3f}, "
                     f"kTo {ph['work']['torso_spring']:+.3f}" for ph in entry["transcription"]["phases"]]
            lines.append(f"| {key} | " + " | ".join(cells) + " |")
        lines.append("")
    if report.get("feasible"):
        lines += ["## Bent-contact gaits under the walker's bounds (gains >= 0)", "",
                  "Zero-cost solve from the relaxed optimum (gains clipped), then cost (4.9) from what it found.", "",
                  "| variant | km/h, m, deg | feasibility: IPOPT | cost: IPOPT, its, cost | judge | controls at 0 |",
                  "|---|---|---|---|---|---|"]
        for r in report["feasible"]:
            if "skipped" in r:
                lines.append(f"| {r['variant']} | {r['point']} | skipped: {r['skipped']} | | | |")
                continue
            j = r.get("judge")
            verdict = "-" if not j else (f"{j['status']} (transcription {j['transcription_error']:.2g}, knee at "
                                         f"contact {j['knee_at_contact_deg']:.2f} deg, "
                                         f"lean {j['torso_lean_deg']:.1f} deg"
                                         f"{', max mult. %.3g' % j['max_floquet'] if j['max_floquet'] else ''})")
            zero = ", ".join(k for k, v in r.get("controls", {}).items() if abs(v) <= 1e-6)
            cost = (f"{r['cost_status']}, {r['cost_iterations']}, {r['cost']:.4g}" if "cost_status" in r else "-")
            feasibility = (f"{r['feasibility_status']}, {r['feasibility_iterations']} its, {r['feasibility_s']:.0f} s, "
                           f"violation {r['feasibility_violation']:.2g}" if "feasibility_status" in r else "(direct)")
            lines.append(f"| {r['variant']} | {', '.join(f'{v:g}' for v in r['point'])} | {feasibility} | {cost} | "
                         f"{verdict} | {zero} |")
    return "\n".join(lines) + "\n"
