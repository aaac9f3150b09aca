"""One corpus case solved as the evaluation solves it (issue 12 item 5's diagnoses:
:mod:`problems.smooth.grf_check`, :mod:`problems.smooth.accel_where`,
:mod:`problems.smooth.truth_check`): the corpus clip of a case name (seed, whole clip), the
smoother's default options with weights replaced, and the solve with its summary line."""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING, Mapping

if TYPE_CHECKING:
    from problems.smooth.corpus import CorpusClip
    from problems.smooth.result import SmoothResult
    from problems.smooth.smoother import SmoothOptions


def default_options(rate_hz: float, iterations: int, threads: int,
                    weights: Mapping[str, float] | None = None) -> SmoothOptions:
    """The smoother's default options at ``rate_hz``, with scalar fields of its default
    :class:`problems.smooth.weights.Weights` (given at 30 Hz) replaced by ``weights``
    (name -> value); raises ValueError for a name that is not such a field or a bad value."""
    from problems.smooth import smoother
    options = smoother.SmoothOptions(rate_hz=rate_hz, max_iterations=iterations, threads=threads)
    for name in weights or {}:
        if name == "rate_hz" or not isinstance(getattr(options.weights, name, None), (int, float)):
            raise ValueError(f"--weight {name}: not a number field of the smoother's Weights")
    return replace(options, weights=replace(options.weights, **dict(weights or {})))


def build_case(case: str, seed: int = 0) -> CorpusClip:
    """The corpus clip (:class:`problems.smooth.corpus.CorpusClip`) ``case`` of ``seed``, whole."""
    from problems.mocap.motion_file import read_motion
    from problems.smooth.corpus import DATA_DIR, build_clip

    clean_name, _, variant = case.rpartition("-")
    if not (DATA_DIR / f"{clean_name}.h5").exists():
        raise ValueError(f"{case}: not a corpus case (no clean clip {clean_name!r})")
    return build_clip(read_motion(DATA_DIR / f"{clean_name}.h5"), clean_name, variant, seed)


def solve(clip: CorpusClip, rate_hz: float, threads: int,
          weights: Mapping[str, float] | None = None) -> tuple[SmoothResult, str]:
    """Smooth the corpus clip ``clip`` (:func:`build_case`) with the evaluation's options;
    (the SmoothResult, a line with the solver's stages and the evaluation's metrics)."""
    from problems.smooth import smoother
    from problems.smooth.metrics import output_of_result, score

    m = clip.motion
    options = default_options(rate_hz, smoother.SmoothOptions().max_iterations, threads, weights)
    result = smoother.smooth_motion(m, options)
    row = score(output_of_result(result, m), m, clip.root_relative)
    head = (f"{clip.name} ({m.n_frames} frames at {m.fps:g} Hz), smoother at {rate_hz:g} Hz"
            + "".join(f", {k} = {v:g}" for k, v in (weights or {}).items()) + ": "
            + ", ".join(f"{s.rate_hz:g} Hz {s.solver_status} {s.iterations} its" for s in result.stages)
            + f"; status {result.status}; MPJPE {row['mpjpe_mm']:.2f} mm, accel {row['accel_mm']:.2f}, "
            + ", ".join(f"{k} {row[k]:.3f}" for k in sorted(row) if k.startswith("grf_")))
    return result, head
