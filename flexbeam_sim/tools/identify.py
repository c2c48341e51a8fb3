"""
`identify RECORDING... --scene START.yaml --out FITTED.yaml`: fit a scene to recordings.

    ros2 run flexbeam_sim identify run1.mcap run2.mcap --scene scenes/lab_motor.yaml \
        --out my_arm.yaml [--report my_arm.md] [--figure my_arm.png] [--validate run3.mcap]
        [--tip-topic tip/deflection] [--tip-meaning deflection|strain|acceleration]
        [--joint-topic joint_states] [--joint hub] [--namespace /arm]
        [--grid-points 8] [--time-step 0.001] [--max-change 0.5] [--quiet]

Reads the recordings (bag/signals.py), fits the start scene's parameters
to them (identify/fit.py: the frequency step, then least squares through
the simulator), writes the fitted scene (loadable as any scene), a report
beside it (FITTED.md unless --report) and a figure of measured against
simulated (FITTED.png unless --figure).  --validate runs the fitted scene
on recordings not used in the fit and adds their residuals to the report
and the figure.  Progress goes to stderr.  A recording the fit cannot use
(cut short, messages lost, too small a signal, another arm) is refused
with the reason: exit status 1, nothing written.

The same from Python: `identify_files(paths, scene, out, ...)`, which
returns the fit's Result.
"""
from __future__ import annotations

import argparse
from pathlib import Path
import sys
import time

from flexbeam_sim.bag.reader import BagError
from flexbeam_sim.bag.signals import read_recording
from flexbeam_sim.bag.signals import Topics
from flexbeam_sim.identify.fit import identify
from flexbeam_sim.identify.fit import Options
from flexbeam_sim.identify.report import figure
from flexbeam_sim.identify.report import report_text
from flexbeam_sim.identify.report import validation_lines
from flexbeam_sim.identify.scene_file import scene_text
from flexbeam_sim.identify.signals import IdentifyError
from flexbeam_sim.identify.signals import TIP_MEANINGS
from flexbeam_sim.identify.simulate import simulate
from flexbeam_sim.model.params import ParameterError
from flexbeam_sim.model.scene import load_scene
import numpy as np

EXIT_REFUSED = 1


def identify_files(paths, scene, out, *, report=None, figure_path=None, validate=(),
                   topics: Topics = Topics(), tip_meaning='deflection', namespace='',
                   options: Options | None = None):
    """
    Fit `scene` (a path or a Scene) to the MCAP recordings `paths`; write `out`.

    The report goes to `report` (default: `out` with .md), the figure to
    `figure_path` (default: .png).  Returns the fit's Result.
    """
    out = Path(out)
    start = load_scene(scene) if isinstance(scene, (str, Path)) else scene
    recordings = [read_recording(p, topics, tip_meaning, namespace) for p in paths]
    result = identify(recordings, start, options)
    checks = [read_recording(p, topics, tip_meaning, namespace) for p in validate]
    columns, rows = [], []
    for recording in checks:
        predicted = simulate(result.scene, recording, result.discretization,
                             result.delay_steps).values
        _add_offsets(result, predicted)
        columns.append((recording, predicted))
        for name, values in predicted.items():
            measured = recording.signals[name].y
            residual = measured - values
            spread = float(np.var(measured))
            rows.append((recording.source, name, float(np.sqrt(np.mean(residual ** 2))),
                         float(np.sqrt(spread)),
                         1.0 - float(np.var(residual)) / spread if spread else 1.0))
    text = report_text(result, f'Identification of {start.name}')
    if rows:
        text += '\n'.join(validation_lines(rows)) + '\n'
    comments = [f'Fitted by `identify` to {", ".join(str(p) for p in paths)}',
                f'from the start scene {start.source}; the report: '
                f'{Path(report or out.with_suffix(".md")).name}.', '']
    comments += [f'{e.name}: {e.value:.6g} {e.unit}' + (
        f' (99 % {e.interval[0]:.6g} to {e.interval[1]:.6g})' if e.interval else
        ' (not identified: held at the start value)') for e in result.estimates]
    out.write_text(scene_text(result.scene, comments))
    try:
        figure(result, figure_path or out.with_suffix('.png'), columns)
    except ImportError as err:      # an optional part: the fit and the scene stand without it
        result.warnings.append(f'no figure: {err} (install python3-matplotlib)')
        text += f'\nNo figure: {err}.\n'
    Path(report or out.with_suffix('.md')).write_text(text)
    result.validation = rows
    return result


def _add_offsets(result, predicted) -> None:
    from flexbeam_sim.identify.parameters import BY_NAME
    for e in result.estimates:
        if e.kind == 'offset' and BY_NAME[e.name].signal in predicted:
            predicted[BY_NAME[e.name].signal] = predicted[BY_NAME[e.name].signal] + e.value


def parse_args(argv):
    p = argparse.ArgumentParser(prog='identify', description=__doc__.split('\n\n')[0])
    p.add_argument('recordings', nargs='+', metavar='RECORDING', help='MCAP recordings to fit')
    p.add_argument('--scene', required=True, help='start scene (a path or a packaged scene)')
    p.add_argument('--out', required=True, help='the fitted scene file to write')
    p.add_argument('--report', help='the report (Markdown; default: OUT with .md)')
    p.add_argument('--figure', help='measured against simulated (PNG; default: OUT with .png)')
    p.add_argument('--validate', nargs='+', default=[], metavar='RECORDING',
                   help='recordings not used in the fit, to check the fitted scene on')
    p.add_argument('--tip-topic', default='tip/deflection')
    p.add_argument('--tip-meaning', default='deflection', choices=sorted(TIP_MEANINGS))
    p.add_argument('--joint-topic', default='joint_states')
    p.add_argument('--joint', default='hub', help="the hub's joint name in joint_states")
    p.add_argument('--namespace', default='', help="the arm's namespace, if several are recorded")
    p.add_argument('--grid-points', type=int, default=None)
    p.add_argument('--time-step', type=float, default=None)
    p.add_argument('--max-change', type=float, default=0.5,
                   help='largest relative difference of the first frequency from the start '
                        'scene that is trusted (default 0.5)')
    p.add_argument('--max-evaluations', type=int, default=40)
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
    return p.parse_args(argv)


def main(argv=None) -> int:
    a = parse_args(sys.argv[1:] if argv is None else argv)
    began = time.monotonic()

    def progress(text):
        print(f'[{time.monotonic() - began:6.1f} s] {text}', file=sys.stderr, flush=True)

    topics = Topics(joint_states=a.joint_topic, tip=a.tip_topic, joint=a.joint)
    options = Options(grid_points=a.grid_points, time_step=a.time_step, max_change=a.max_change,
                      max_evaluations=a.max_evaluations, progress=None if a.quiet else progress)
    try:
        result = identify_files(a.recordings, a.scene, a.out, report=a.report,
                                figure_path=a.figure, validate=a.validate, topics=topics,
                                tip_meaning=a.tip_meaning, namespace=a.namespace,
                                options=options)
    except (IdentifyError, BagError, ParameterError) as err:
        print(f'identify: {err}', file=sys.stderr)
        return EXIT_REFUSED
    for e in result.estimates:
        shown = (f'{e.interval[0]:.6g} to {e.interval[1]:.6g}' if e.interval
                 else f'not identified ({e.note}); {e.hint}')
        print(f'{e.name:<20} {e.value:.6g} {e.unit}  [{shown}]')
    print(f"first natural frequency {result.frequencies['fitted']:.6g} Hz "
          f"(start {result.frequencies['start']:.6g} Hz)")
    for w in result.warnings:
        print(f'warning: {w}')
    print(f'wrote {a.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
