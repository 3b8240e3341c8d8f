"""Grade one script against one assignment: every scenario sandboxed, reported, rubric-scored.

For each scenario: :func:`server.runner.run.run_sandboxed` with the assignment's engine
config for it; :func:`planner.report.build_report` with the assignment's scoring parameters
and flight envelope; the start and target formations checked on the recording
(:mod:`server.grading.formation_check`); the rubric evaluated on the namespace
(:mod:`server.grading.namespace`). Aggregation: see :mod:`server.grading.results`.
"""

from __future__ import annotations

from dataclasses import dataclass

from planner.findings import Outcome
from planner.recording import Recording
from planner.report import Report, build_report
from server.grading.criteria import evaluate
from server.grading.follow_check import check_following
from server.grading.formation_check import FormationResult, check_formation
from server.grading.loader import LoadedAssignment
from server.grading.namespace import TargetResult, namespace
from server.grading.results import CriterionResult, CriterionSummary, GradeResult, ScenarioResult
from server.runner.run import run_sandboxed
from server.runner.sandbox import Limits, Mode


@dataclass(frozen=True)
class ScenarioRun:
    """A graded scenario with its artefacts (the report and the recording)."""

    result: ScenarioResult
    report: Report
    recording: Recording
    #: What held the script (the sandbox's description).
    isolation: str
    #: The script's stdout and stderr, capped by the sandbox.
    stdout: str = ""
    stderr: str = ""


@dataclass(frozen=True)
class Graded:
    """A graded script: the JSON result, and each scenario's artefacts by scenario name."""

    result: GradeResult
    runs: dict[str, ScenarioRun]


def rubric_results(loaded: LoadedAssignment, report: Report, recording: Recording
                   ) -> tuple[list[CriterionResult], TargetResult]:
    """The rubric evaluated on one scored show, and how it met the target formation."""
    spec = loaded.spec
    tol = spec.constraints.completion_tolerance_m
    start = check_formation(recording, loaded.start_points, tol) \
        if loaded.start_points is not None else _landed_start(recording)
    met = check_formation(recording, loaded.target_points, tol)
    after = met.reached and start.reached and met.first_s >= start.first_s
    lead = spec.leader
    formation = None if lead is None else check_following(
        recording, lead, recording.pos[0, lead.drone].astype(float), tol)  # at home at 0 s
    target = TargetResult(**met.model_dump(), after_start=after)
    ns = namespace(report, start, target, formation)
    names = spec.names()
    out = []
    for c in spec.rubric:
        v = evaluate(c.parsed, ns, names, c.partial_operand, c.scale)
        out.append(CriterionResult(name=c.name, points=c.weight * v.credit, max_points=c.weight,
                                   passed=v.passed, value=v.value, message=v.message))
    return out, target


def _landed_start(recording: Recording) -> FormationResult:
    """Without a start formation the show starts on the home grid: met at t = 0."""
    t0 = float(recording.t[0])
    return FormationResult(reached=True, first_s=t0, hold_s=0.0, visited=1.0, worst_gap_m=0.0)


def grade_scenario(loaded: LoadedAssignment, scenario_name: str, script_text: str,
                   script_name: str = "script.py", mode: Mode = "auto") -> ScenarioRun:
    """Fly, score and grade one scenario (raises ``SandboxStartError`` on a machine fault)."""
    spec = loaded.spec
    scenario = next(s for s in spec.scenarios if s.name == scenario_name)
    limits = Limits(wall_s=spec.constraints.wall_limit_s)
    run = run_sandboxed(script_text, spec.engine_config(scenario), limits, mode, script_name,
                        spec.leader)
    result, report = score_flight(loaded, scenario_name, run.recording, run.outcome, run.message,
                                  run.timings.get("total_s", 0.0))
    return ScenarioRun(result, report, run.recording, run.isolation.describe(), run.stdout,
                       run.stderr)


def score_flight(loaded: LoadedAssignment, scenario_name: str, recording: Recording,
                 outcome: Outcome, message: str, run_s: float) -> tuple[ScenarioResult, Report]:
    """A flown scenario (however it was flown: the sandbox, a live session) scored by the
    assignment's rubric; names the assignment and scenario in ``recording.meta``."""
    spec = loaded.spec
    scenario = next(s for s in spec.scenarios if s.name == scenario_name)
    recording.meta["assignment"] = loaded.slug
    recording.meta["scenario"] = scenario.name
    report = build_report(recording, spec.scoring_params(), limits=spec.drone_limits())
    criteria, target = rubric_results(loaded, report, recording)
    result = ScenarioResult(
        name=scenario.name, kind=scenario.kind, seed=scenario.seed, outcome=outcome,
        message=message, points=sum(c.points for c in criteria), max_points=spec.max_points,
        criteria=criteria, run_s=run_s, target=target)
    return result, report


def grade(loaded: LoadedAssignment, script_text: str, script_name: str = "script.py",
          mode: Mode = "auto") -> Graded:
    """Every scenario of the assignment, aggregated (see :mod:`server.grading.results`)."""
    runs = {s.name: grade_scenario(loaded, s.name, script_text, script_name, mode)
            for s in loaded.spec.scenarios}
    results = [r.result for r in runs.values()]
    by_kind = {k: [r for r in results if r.kind == k] for k in ("validation", "test")}
    counted = "test" if by_kind["test"] else "validation"
    summaries = [
        CriterionSummary(name=c.name, max_points=c.weight, points=_mean(
            [next(x.points for x in r.criteria if x.name == c.name) for r in by_kind[counted]]))
        for c in loaded.spec.rubric]
    result = GradeResult(
        assignment=loaded.slug, title=loaded.spec.title, script=script_name,
        score=_mean([r.points for r in by_kind[counted]]), max_score=loaded.spec.max_points,
        counted=counted, validation_score=_mean_or_none(by_kind["validation"]),
        test_score=_mean_or_none(by_kind["test"]), criteria=summaries, scenarios=results,
        isolation=runs[results[-1].name].isolation)
    return Graded(result, runs)


def _mean(values: list[float]) -> float:
    return float(sum(values) / len(values))


def _mean_or_none(results: list[ScenarioResult]) -> float | None:
    return _mean([r.points for r in results]) if results else None
