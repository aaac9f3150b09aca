"""bench.gaits_nlp_split's IPOPT log split and its report, on a small made-up log and rows."""

import math

from bench.gaits_nlp_split import ipopt_split
from bench.gaits_nlp_split_report import report_markdown

LOG = """iter    objective    inf_pr   inf_du lg(mu)  ||d||  lg(rg) alpha_du alpha_pr  ls
   0  1.0000000e-01 1.00e-03 1.00e+00  -5.0 0.00e+00    -  0.00e+00 0.00e+00   0
   1  9.0000000e-02 5.00e-04 2.00e-01  -5.0 1.00e-01   2.0 1.00e+00 1.00e+00h  3
   2r 9.0000000e-02 5.00e-04 9.99e+02  -3.0 0.00e+00    -  0.00e+00 0.00e+00R  1
OverallAlgorithm....................:      2.374 (sys:      0.225 wall:      5.481)
StdAugSystemSolverMultiSolve.......:      1.714 (sys:      0.215 wall:      4.125)
 LinearSystemSymbolicFactorization..:      0.031 (sys:      0.000 wall:      0.069)
 LinearSystemBackSolve..............:      0.396 (sys:      0.007 wall:      0.930)
Function Evaluations................:      0.494 (sys:      0.007 wall:      1.078)
 Lagrangian Hessian.................:      0.262 (sys:      0.001 wall:      0.541)
"""


def test_ipopt_split_reads_timers_and_iterations():
    split = ipopt_split(LOG)
    assert split["algorithm_cpu_s"] == 2.374 and split["linear_solver_cpu_s"] == 1.714
    assert split["back_solve_cpu_s"] == 0.396 and split["hessian_cpu_s"] == 0.262
    assert math.isnan(split["kkt_solves_cpu_s"])          # absent from this log
    assert (split["restoration_iterations"], split["corrected_iterations"], split["line_search_trials"]) == (1, 1, 4)


def test_report_puts_a_variant_beside_the_committed_options():
    solve = dict(ipopt_split(LOG), iterations=3)
    row = dict(case="s1", kind="first-pass", target=[4.5, 0.7, 0.0], status="solved", intervals=54, build_s=1.0,
               loadavg=2.0, solves=[solve], cost=0.1, w=[0.0, 1.0])
    faster = dict(row, variant="amf", solves=[dict(solve, algorithm_cpu_s=1.187)], w=[0.0, 1.5])
    text = report_markdown([dict(row, variant="committed"), faster])
    assert "| s1 (first-pass) | amf | solved (solved) | 3 (3) | 1.19 (2.37) | 2.00 |" in text
    assert "| 5.0e-01 |" in text                                  # max |dw| against the committed optimum
