"""
The identification report (Markdown) and its figure: measured against simulated.

The report lists each parameter with its 99 % interval, or why it is not
identified and which maneuver would identify it; the modes measured and
simulated; the residuals per signal; warnings.  `validation` does the same
for recordings the fit did not use.
"""
from __future__ import annotations

from flexbeam_sim.identify.signals import SIGNALS


def _g(value, digits=5) -> str:
    return f'{value:.{digits}g}'


def report_text(result, title='Identification') -> str:
    lines = [f'# {title}', '',
             f'Start scene: `{result.start_scene.source}`; model: {result.discretization.method},'
             f' {result.discretization.grid_points} cells, time step '
             f'{result.discretization.time_step:g} s; {result.evaluations} simulations; '
             f'condition number of the scaled Jacobian {_g(result.condition, 3)}.', '',
             '## Parameters', '',
             '| parameter | start | fitted | 99 % interval | unit | note |',
             '|---|---:|---:|---|---|---|']
    for e in result.estimates:
        interval = e.interval
        shown = f'{_g(interval[0])} to {_g(interval[1])}' if interval else 'not identified'
        note = e.note if e.identified else f'{e.note}; would be identified by: {e.hint}'
        lines.append(f'| {e.label} | {_g(e.start)} | {_g(e.value)} | {shown} | {e.unit} | '
                     f'{note} |')
    if result.delay_steps is not None:
        span = result.delay_interval
        sensors = result.start_scene.sensors
        lines.append(f'| sensor delay | {sensors.delay_steps if sensors else 0} '
                     f'| {result.delay_steps} | '
                     f'{f"{span[0]} to {span[1]}" if span else "-"} | model steps | chosen by '
                     'profiling the cost over neighbouring whole steps |')
    lines += ['', '## Natural frequencies (hub held, first mode)', '',
              f"start scene {_g(result.frequencies['start'], 6)} Hz, fitted scene "
              f"{_g(result.frequencies['fitted'], 6)} Hz", '',
              '## Free vibration after the maneuver (matrix pencil)', '',
              '| recording | window (s) | measured Hz (damping) | start scene | fitted scene |',
              '|---|---|---|---|---|']
    for v in result.vibrations:
        lines.append(f'| {v.source} | {v.start:.3f} to {v.end:.3f} | {_modes(v.measured)} | '
                     f'{_modes(v.start_model)} | {_modes(v.fitted_model)} |')
    lines += ['', '## Residuals per signal', '',
              '| recording | signal | topic | samples | residual RMS | noise | explained |',
              '|---|---|---|---:|---:|---:|---:|']
    for s in result.signals:
        lines.append(f'| {s.source} | {s.name} | {s.topic} | {s.samples} | {_g(s.rms, 3)} | '
                     f'{_g(s.noise, 3)} | {s.explained:.5%} |')
    if result.warnings:
        lines += ['', '## Warnings', ''] + [f'- {w}' for w in result.warnings]
    return '\n'.join(lines) + '\n'


def _modes(modes) -> str:
    return ', '.join(f'{m.frequency:.5g} ({m.damping:.2g})' for m in modes[:3]) or '-'


def figure(result, path, validations=()) -> None:
    """Draw measured against simulated, a row per signal and a column per recording."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    columns = list(zip(result.recordings, result.predictions)) + list(validations)
    names = [n for n in SIGNALS if any(n in p for _, p in columns)]
    fig, axes = plt.subplots(len(names), len(columns), figsize=(5.5 * len(columns),
                             2.2 * len(names)), squeeze=False, sharex='col')
    for c, (recording, predicted) in enumerate(columns):
        for r, name in enumerate(names):
            ax = axes[r][c]
            if name not in predicted:
                ax.set_visible(False)
                continue
            series = recording.signals[name]
            ax.plot(series.t, series.y, '.', ms=2, color='0.5', label='measured')
            ax.plot(series.t, predicted[name], '-', lw=1, color='C0', label='fitted scene')
            ax.set_ylabel(f'{name} ({series.unit(recording.tip_meaning)})')
            if r == 0:
                used = 'fit' if c < len(result.recordings) else 'validation'
                ax.set_title(f'{recording.source.split("/")[-1]} ({used})', fontsize=9)
                ax.legend(fontsize=7, loc='upper right')
        axes[-1][c].set_xlabel('t (s)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def validation_lines(rows) -> list:
    """Give report lines for (recording, signal, rms, spread, explained) of unused recordings."""
    lines = ['', '## Validation on recordings not used in the fit', '',
             '| recording | signal | residual RMS | signal RMS | explained |',
             '|---|---|---:|---:|---:|']
    for source, name, rms, spread, explained in rows:
        lines.append(f'| {source} | {name} | {_g(rms, 3)} | {_g(spread, 3)} | '
                     f'{explained:.4%} |')
    return lines
