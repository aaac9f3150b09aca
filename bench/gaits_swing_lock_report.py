"""Markdown of ``bench.gaits_swing_lock``'s results (results/bench/gaits_swing_lock.md)."""

from __future__ import annotations

import math


def markdown(rows: list[dict], command: str, kkt: dict | None = None) -> str:
    lines = ["# Kneed Walker swing-lock knee sequences at +4.3 deg", "",
             f"`{command}` (see its docstring). Bounds: committed = the walker's (kK1, dK1, dTo >= 0), relaxed = "
             "those may be negative (labelled counterfactual). knee: bend of the swing knee at contact (deg); "
             "lean: torso lean from the slope normal, forward positive (deg).", "",
             "| sequence | bounds | km/h, m, deg | start | IPOPT, its, s | cost | judge | knee deg | lean deg "
             "| kK1, dK1, dTo | max abs Floquet | controls on a bound (multiplier) | largest inequality multipliers |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        where = ", ".join(f"{v:g}" for v in r["point"])
        if "skipped" in r:
            lines.append(f"| {r['sequence']} | {r['bounds']} | {where} | skipped: {r['skipped']} |" + " - |" * 9)
            continue
        j = r.get("judge", {})
        c = r["controls"]
        bound = ", ".join(f"{n}={v['value']:.3g} {v['bound']} ({v['multiplier']:.2g})"
                          for n, v in r["controls_at_bounds"].items())
        top = sorted(((v["max_multiplier"], k) for k, v in r["constraints"].items() if v["max_multiplier"]),
                     reverse=True)[:3]
        verdict = j.get("status", "-") + (f": {j['reason'][:90]}" if j.get("reason") else "")
        floquet = j.get("max_floquet")
        lines.append(
            f"| {r['sequence']} | {r['bounds']} | {where} | {r['start']} | {r['ipopt_status']}, {r['iterations']}, "
            f"{r['solve_s']:.0f} | {r['cost']:.4g} | {verdict} | {_num(j.get('knee_at_contact_deg'))} | "
            f"{_num(j.get('torso_lean_deg'))} | {c['kK1']:.3g}, {c['dK1']:.3g}, {c['dTo']:.3g} | {_num(floquet)} | "
            f"{bound or '-'} | {'; '.join(f'{k} {m:.2g}' for m, k in top) or '-'} |")
    if kkt:
        lines += ["", "## What the relaxed bent-contact optima at +4.3 deg are pressed against", "",
                  "`python -m bench.gaits_swing_lock --kkt`: each stored optimum of `bench.gaits_uphill_energy` "
                  "re-solved warm to its KKT point on the relaxed NLP (a point without one: solved from the nearest "
                  "one's optimum); the largest inequality multipliers (d cost / d bound, with the active rows) and the "
                  "gains the walker's bounds (>= 0) forbid.", "",
                  "| km/h_m_deg | start | IPOPT, its | cost | largest multipliers (active rows) "
                  "| controls on a bound | kK1, dK1, dTo | kTo, phi0To, iota |", "|---|---|---|---|---|---|---|---|"]
        for key, k in kkt.items():
            if "skipped" in k:
                lines.append(f"| {key} | skipped: {k['skipped']} | - | - | - | - | - | - |")
                continue
            g = k["gains"]
            top = "; ".join(f"{m['kind']} {m['multiplier']:.3g} ({m['active_rows']})"
                            for m in k["largest_multipliers"] if m["multiplier"] > 1e-6)
            bound = ", ".join(f"{n}={v['value']:.3g} {v['bound']} ({v['multiplier']:.2g})"
                              for n, v in k["controls_at_bounds"].items()) or "-"
            lines.append(f"| {key} | {k.get('start', 'stored optimum')} | {k['ipopt_status']}, {k['iterations']} | "
                         f"{k['cost']:.4g} | {top} | {bound} | "
                         f"{g['kK1']:.3g}, {g['dK1']:.3g}, {g['dTo']:.3g} | {g['kTo']:.3g}, {g['phi0To']:.3g}, "
                         f"{g['iota']:.3g} |")
    return "\n".join(lines) + "\n"


def _num(value) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.3g}"
