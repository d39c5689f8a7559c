"""``mechtol analyze | synthesize | validate SPEC``: the study commands of the CLI.

Tables go to stdout (or one JSON document with ``--json``), progress to stderr (``--quiet``
silences it).  Exit codes: 0 done (for ``synthesize`` and ``validate``: no reject), 1 bad
input, 2 usage, 3 internal error, 4 the tolerance table has rejects.
"""

from __future__ import annotations

import argparse
import json
from contextlib import contextmanager

import numpy as np
from rich.console import Console
from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn
from rich.table import Table
from rich.text import Text

from ..errors import InputError
from .issued import tolerance_table
from .poses import loaded, poses_line, poses_out
from .safety import escape_rich as _e
from .texts import comparison_cells, linear_text, reject_text, volume_ratios

EXIT_REJECTS = 4


@contextmanager
def _progress(quiet: bool, err: Console):
    if quiet or not err.is_terminal:  # a log or a pipe gets no progress (nor its blank line)
        yield lambda step: None
        return
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(),
                  console=err, transient=True) as bar:  # fmt: skip
        task = bar.add_task("loading the study")

        def step(text: str) -> None:
            bar.update(task, description=text)

        yield step


def run(args: argparse.Namespace, console: Console, err: Console, json_safe) -> int:
    """Run one study command; returns the exit code."""
    from ..study.study import load_study
    from ..study.workflow import analyze, read_tolerances, synthesize, validate
    from .arguments import check_combinations, check_outputs

    check_combinations(args)
    check_outputs(args)  # before anything is computed
    if args.command == "sweep":
        return _sweep(args, console, err, json_safe)
    study = holds = None
    if args.command == "synthesize" and not args.certify:
        study = load_study(args.spec)
        args.certify, holds = _by_default(args, study)
    if args.command == "certify" or getattr(args, "certify", False):
        from .certify import run_certify, run_synthesize_certified

        run_one = run_certify if args.command == "certify" else run_synthesize_certified
        return run_one(args, console, json_safe, lambda: _progress(args.quiet or args.json, err),
                       study=study)  # fmt: skip
    with _progress(args.quiet or args.json, err) as step:
        study = study or load_study(args.spec)
        loaded(args, study)
        paths = []
        if args.command == "analyze":
            result = analyze(study, progress=step)
        elif args.command == "synthesize":
            from .report import REPORT_SAMPLES

            samples = REPORT_SAMPLES if getattr(args, "report", None) else 0
            result = synthesize(study, args.method, compare=args.compare, samples=samples,
                                progress=step)  # fmt: skip
        else:
            tol = read_tolerances(study, args.tolerances)
            result = validate(study, tol, samples=args.samples, seed=args.seed, progress=step)
        if getattr(args, "report", None):  # the long write first: the table is one rename
            from .report import write_report

            step("report")
            paths += write_report(result, args.report, force=args.force, holds=holds)
        if getattr(args, "output", None):
            from .table import write_table

            paths.insert(0, write_table(result, args.output, force=args.force, holds=holds))
        poses = poses_out(args, study)
    if args.json:
        doc = {"command": args.command, **result.to_dict()}
        if holds is not None:
            doc["guarantee"] = {"certified": False, "holds": holds}
        if paths:
            doc["report"] = [str(p) for p in paths]
        poses_line(poses, doc)
        print(json.dumps(json_safe(doc), indent=2, ensure_ascii=False, allow_nan=False))
    else:
        for table in tables(result):
            console.print(table)
        if holds is not None:
            console.print(f"what holds: {_e(holds)}")
        for p in paths:
            console.print(f"{'report' if p.suffix in ('.html', '.md') else 'table'}: {_e(str(p))}")
        if poses is not None:
            console.print(poses_line(poses))
    if args.command == "validate" and not result.passed:
        return EXIT_REJECTS
    if args.command == "synthesize" and not result.validation.passed:
        return EXIT_REJECTS  # a heuristic's box with rejects: printed, and flagged
    return 0


def _by_default(args, study) -> tuple[bool, str | None]:
    """Whether ``synthesize`` certifies over the study's region by default, and else what
    its table holds (None for a study without a region: its poses are the task)."""
    if study.region is None:
        if args.budget_given:
            name = args.budget_given[0].replace("_", "-")
            raise InputError(f"--{name}: {study.path} has no [poses] region (nor sample "
                             "ranges) to certify over")  # fmt: skip
        return False, None
    n = len(study.mechanism.poses)
    why = "--no-certify" if args.no_certify else _obstacle(args, study)
    if why is None:
        return True, None
    if args.budget_given:  # --no-certify with them is a usage error, refused before
        name = args.budget_given[0].replace("_", "-")
        raise InputError(f"--{name} applies to the certification, which this run skips "
                         f"({why}); remove it, or what keeps the certification out")  # fmt: skip
    judge = "" if "mechtol certify" in why else (
        "; `mechtol certify --tolerances` judges a written table there")  # fmt: skip
    return False, (f"verified at the {n} sampled postures only; not certified over the region "
                   f"({why}{judge})")


def _obstacle(args, study) -> str | None:
    """What keeps the default certification from a synthesis (None: nothing)."""
    from ..models.legs import LegsClosure

    method = args.method or study.method
    for given, why in (
        (method != "exact", f"the {method} method's table"),
        (study.method != "exact", f"synthesis.method = {study.method} in the study"),
        (bool(getattr(study.chain, "coupled", False)),
         "certification, here and in mechtol certify, does not cover coupled joints (a "
         "joint mimics another)"),
        (isinstance(getattr(study.mechanism, "closure", None), LegsClosure),
         "a platform on legs, whose certification takes minutes where a hexapod's takes "
         "seconds: synthesize --certify runs it"),
        (getattr(study.mechanism, "closure", None) is not None and study.calibration is not None,
         "mechtol certify bounds a calibrated serial robot only, not a parallel one"),
        (study.statistical is not None, "a statistical table, [synthesis.statistical]"),
        (args.compare, "--compare"),
        (getattr(args, "report", None) is not None, "--report"),
        (bool(study.blocks) or study.orients,
         "mechtol certify bounds the tool position only, not its orientation"),
        (study.accuracy.per_axis,
         "mechtol certify bounds the Euclidean norm, not accuracy.per_axis"),
    ):  # fmt: skip
        if given:
            return why
    return None


def _sweep(args, console: Console, err: Console, json_safe) -> int:
    from ..study.study import load_study
    from ..study.sweep import dask_executor, study_sweep
    from ..study.workers import second_interrupt_exits
    from .signals import terminate_on_sigterm

    study = load_study(args.spec)
    loaded(args, study)
    if study.spec.sweep is None:
        raise InputError(f"{study.path}: no [sweep] table (see docs/spec.md)")
    ex = dask_executor(args.scheduler) if args.scheduler else None
    quiet = args.quiet or args.json or not err.is_terminal
    with terminate_on_sigterm():
        try:
            with Progress(console=err, transient=True, disable=quiet) as bar:
                task = bar.add_task("designs", total=None)

                def step(done: int, total: int) -> None:
                    bar.update(task, completed=done, total=total)

                result = study_sweep(study, executor=ex, workers=args.workers, progress=step)
        finally:
            if ex is not None:
                _close(ex)
        with second_interrupt_exits():  # interrupted: a second Ctrl-C exits at once
            return _sweep_output(args, study, result, console, err, json_safe)


def _sweep_output(args, study, result, console: Console, err: Console, json_safe) -> int:
    from ..errors import one_line

    top = study.spec.sweep.top
    feasible = int(np.isfinite(result.log_volume).sum())
    if result.interrupted:
        err.print(Text(f"mechtol: interrupted: {len(result.designs)} of {result.planned} "
                       "designs finished; they follow"), soft_wrap=True)  # fmt: skip
    elif feasible == 0:
        note = next((n for n in result.notes if n), "")
        raise InputError(f"no design of the sweep is feasible ({len(result.designs)} tried); "
                         f"the first says: {one_line(note)}")  # fmt: skip
    if args.plot and feasible:
        from dataclasses import replace

        from .. import plots
        from .safety import escape_tex

        labelled = replace(result, names=tuple(escape_tex(n) for n in result.names))
        plots.save_as(plots.plot_sweep(labelled), args.plot, force=args.force)
    code = 130 if result.interrupted else 0
    if args.json:
        doc = {"command": "sweep", "study": study.name, **result.to_dict(top)}
        print(json.dumps(json_safe(doc), indent=2, ensure_ascii=False, allow_nan=False))
        return code
    t = Table(
        title=f"{_e(study.name)}: best of {len(result.designs)} designs "
        f"({study.requirement_text()})"
    )
    for n in result.names:
        t.add_column(_e(n), justify="right")
    t.add_column("RI2", justify="right")
    t.add_column("log10 volume", justify="right")
    # the designs as the [sweep] table gives them: m, and angles in the study's angle unit
    k = np.where([study.chain.is_angle(n) for n in result.names],
                 180 / np.pi if study.spec.mechanism.angle_unit == "deg" else 1.0, 1.0)
    for i in result.best(top):
        t.add_row(*[f"{v + 0.0:.6g}" for v in result.designs[i] * k], f"{result.ri2[i]:.4g}",
                  f"{result.log_volume[i]:.4f}")  # fmt: skip
    console.print(t)
    if args.plot and feasible:
        console.print(f"figure: {_e(args.plot)}")
    return code


def _close(ex) -> None:
    """Shut an executor down without waiting; pending designs are cancelled (Ctrl-C)."""
    try:
        ex.shutdown(wait=False, cancel_futures=True)
    except TypeError:  # Dask's ClientExecutor has no cancel_futures
        ex.shutdown(wait=False)
    client = getattr(ex, "_client", None)  # a Dask executor: let go of the cluster
    if client is not None:
        client.close()


def tables(result) -> list[Table]:
    """Rich tables of an analysis, synthesis or validation."""
    from ..study.workflow import Analysis, Synthesis
    from .statistical import statistical_tables

    if isinstance(result, Analysis):
        return _analysis_tables(result)
    if isinstance(result, Synthesis):
        return _synthesis_tables(result) + statistical_tables(result)
    return _validation_tables(result) + statistical_tables(result)


def _analysis_tables(a) -> list[Table]:
    s, st = a.sensitivity, a.study
    t = Table(title=f"{_e(st.name)}: sensitivity at {len(s.poses)} poses ({_e(st.poses_note)})")
    cols = ("pose", "RI1", "RI2") + (() if a.type2 is None else ("cond ∂g/∂X",))
    for col in cols:
        t.add_column(col, justify="right" if col != "pose" else "left")
    for i in a.restrictive:
        extra = () if a.type2 is None else (f"{a.type2[i]:.4g}",)
        t.add_row(_e(s.poses.labels[i]), f"{s.ri1[i]:.4g}", f"{s.ri2[i]:.4g}", *extra)
    t.caption = (
        f"the {len(a.restrictive)} most restrictive poses (largest RI2); "
        f"global RI2 {s.global_ri2:.4g}"
    )
    if a.type2 is not None:
        k = int(np.argmax(a.type2))
        t.caption += (f"; nearest a Type 2 singularity: {_e(s.poses.labels[k])}, cond ∂g/∂X "
                      f"{a.type2[k]:.4g} (1 at best; poses above 1e4 are refused)")  # fmt: skip
    imp = Table(title="parameters by largest effect on the tool position")
    imp.add_column("parameter")
    imp.add_column("max ‖∂E/∂p‖", justify="right")
    imp.add_column("unit")
    if a.rotation is not None:
        imp.title = "parameters by largest share of the position or orientation bound"
        imp.add_column("max ‖∂ω/∂p‖", justify="right")
        imp.add_column("unit")
    for i, (n, v) in enumerate(zip(a.ranking, a.importance)):
        angle = st.is_angle(n)
        rot = [] if a.rotation is None else [f"{a.rotation[i]:.4g}",
                                             f"rad/{'rad' if angle else 'm'}"]  # fmt: skip
        imp.add_row(_e(n), f"{v:.4g}", "m/rad" if angle else "m/m", *rot)
    if a.no_effect:
        from ..study.workflow import exclusion_advice

        none = _e(", ".join(a.no_effect))
        imp.caption = (f"no effect at any pose (below 1e-9 of the largest): {none}; "
                       f"{_e(exclusion_advice(a.no_effect))}")  # fmt: skip
    return [t, imp]


def calibration_text(st, cal) -> str:
    """After calibration: what is identified, the noise floor, what calibration absorbs, and
    the gain over the table without calibration (or why there is none)."""
    unit, size = st.error_unit
    out = (f"after calibration (identified: {', '.join(cal.identify)}; condition "
           f"{cal.condition:.3g}; noise floor {cal.noise_floor / size:.4f} {unit} at "
           f"{cal.noise_floor_pose}; {st.calibration.note})")
    if cal.absorbed:
        out += f"; absorbed by calibration (at their maximum): {', '.join(cal.absorbed)}"
    if cal.gain is not None:
        out += f"; {cal.gain:.3g}× the uncalibrated table (geometric mean)"
    else:
        out += f"; no table without calibration: {cal.uncalibrated_note}"
    return out


def _synthesis_tables(r) -> list[Table]:
    st, b, v = r.study, r.box, r.validation
    cal = getattr(r, "calibration", None)
    t = tolerance_table(st, r.issued, f"{_e(st.name)}: tolerances ({b.method}, {b.status}), "
                        f"{st.requirement_text()}",
                        None if cal is None else cal.noise_share)  # fmt: skip
    down = r.issued.stepped_down
    t.caption = (
        f"the printed table, verified: worst error {_e(linear_text(st, v))}, "
        f"{_e(st.error_text(v.worst_nonlinear, v.nonlinear_blocks, v.linear.poses))} "
        "(full model); " + ("no rejects" if v.passed else "REJECTS")
        + (f"; stepped down after rounding: {_e(', '.join(dict.fromkeys(down)))}" if down else "")
        + ("" if cal is None else "; " + _e(calibration_text(st, cal)))
    )
    out = [t]
    if r.comparison:
        c = Table(title="comparison of methods")
        for col in (
            "method",
            "volume ratio",
            "worst linear / C",
            "worst full / C",
            "rejects",
            "note",
        ):
            c.add_column(col)
        ratios, ref = volume_ratios(r.comparison)
        for row, vol in zip(r.comparison, ratios):
            c.add_row(row.method, vol, *(_e(x) for x in comparison_cells(row)))
        c.caption = ("each method's table rounded onto the study's steps and validated as the "
                     f"headline's (worst linear and full-model error / C); volumes relative to "
                     f"{ref}'s; the tables themselves: --json or --report" if ref is not None
                     else "no method gave a table")  # fmt: skip
        out.append(c)
    return out


def _validation_tables(r) -> list[Table]:
    st, b = r.study, r.box
    after = "" if st.calibration is None else (  # what the errors are: after calibration
        ", after a simulated calibration of each robot (full model, Gauss-Newton)")
    t = Table(title=f"{_e(st.name)}: validation of the tolerance table, "
              f"{st.requirement_text()}{after}")  # fmt: skip
    t.add_column("check")
    t.add_column("worst error", justify="right")
    t.add_column("reject rate", justify="right")
    t.add_column("yield", justify="right")
    t.add_row("exact worst case, linear", st.error_text(b.linear.worst, b.linear.block_errors),
              "0" if b.linear.passed else "> 0", "—")  # fmt: skip
    t.add_row("full model at the corners", st.error_text(b.worst_nonlinear, b.nonlinear_blocks),
              "—", "—")  # fmt: skip
    for mc in (r.linear_mc, r.nonlinear_mc):
        t.add_row(f"Monte Carlo ({mc.model}, {mc.samples:,} robots, {mc.distribution})",
                  f"{mc.max_error * 100:.2f} % of the requirement" if st.blocks
                  else st.error_text(mc.max_error),
                  reject_text(mc), f"{mc.yield_:.4%}")  # fmt: skip
    stat = getattr(r.statistical, "passed", None)
    if stat is not None:  # judged by its reject-rate target; the worst case said apart
        t.caption = f"{_worst_case_verdict(st, r)}; {_statistical_verdict(r.statistical)}"
    else:
        t.caption = "passed: no rejects" if r.passed else "REJECTS: the table lets parts exceed C"
    return [t]


def _worst_case_verdict(st, r) -> str:
    """The worst-case requirement of a statistical study: met or not, never 'passed'."""
    b = r.box
    if b.passed:
        return "worst case: within C"
    return (f"worst case: exceeds C ({_e(st.error_text(max(b.linear.worst, b.worst_nonlinear)))}"
            f"; a statistical table's worst-case rejects are by design)")  # fmt: skip


def _statistical_verdict(stat) -> str:
    """The study's own criterion (the rate at the worst pose against the target) and the
    share of robots that fail at one pose or more."""
    from ..study.statistical import task_text
    from .statistical import rate_text, robots_verdict, simulated_pose_text

    r, target = stat.rate, stat.settings.reject_rate
    if stat.settings.per == "robot" and stat.robots is not None:
        verdict = robots_verdict(stat.robots, stat.settings, stat.study)
        return (f"statistical: {verdict}; reject rate ≤ "
                f"{rate_text(r.worst_rate)} at the worst pose ({_e(r.worst_pose)})")
    ok = "yes" if stat.passed else "NO"
    sim = simulated_pose_text(stat.robots, r)
    if sim:  # bounded errors: judged by the simulated worst pose
        return (f"statistical: ≤ {rate_text(r.worst_rate)} at the worst pose "
                f"({_e(r.worst_pose)}) (certified){sim} ≤ target {rate_text(target)} per "
                f"pose? {ok}")
    robots = "" if stat.robots is None else (
        f"; {stat.robots.text()} fail at one of {task_text(stat.study, stat.robots.poses)} or "
        "more (95 %, "
        f"{stat.robots.how}, linear model)")  # fmt: skip
    return (f"statistical: ≤ {rate_text(r.worst_rate)} at the worst pose "
            f"({_e(r.worst_pose)}) ≤ target {rate_text(target)} per pose? {ok}{robots}")
