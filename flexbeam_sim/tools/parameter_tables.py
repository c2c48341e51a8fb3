"""
Write the nodes' parameter tables, and the simulator's outputs, into the docs.

    python -m flexbeam_sim.tools.parameter_tables [--check]

Each node module declares its parameters in one `PARAMETERS` mapping (name ->
(default, ParameterDescriptor)); the tables are made from it, so the
documentation cannot drift from what the node declares.  A table sits
between `<!-- parameters:NODE -->` and `<!-- /parameters:NODE -->` in a file;
the outputs table (flexbeam_sim/sim/outputs.py) between `<!-- outputs:sim -->`
and `<!-- /outputs:sim -->`.  `--check` exits 1 when a file is out of date
instead of writing it.
"""
from __future__ import annotations

import argparse
import importlib
from pathlib import Path
import re
import sys

REPO = Path(__file__).resolve().parents[2]
NODES = {
    'sim': 'flexbeam_sim.nodes.sim_node',
    'trajectory': 'flexbeam_sim.nodes.trajectory_node',
    'pd_controller': 'flexbeam_sim.nodes.pd_controller',
}
FILES = ('README.md', 'docs/nodes.md')


def _range(descriptor) -> str:
    for ranges in (descriptor.floating_point_range, descriptor.integer_range):
        if ranges:
            return f'{ranges[0].from_value:g} … {ranges[0].to_value:g}'
    return descriptor.additional_constraints or ''


def _type(default) -> str:
    return {bool: 'bool', int: 'int', float: 'double', str: 'string'}.get(
        type(default), type(default).__name__)


def _default(default) -> str:
    if isinstance(default, str):
        return f"`'{default}'`" if default else "`''`"
    if isinstance(default, bool):
        return f'`{str(default).lower()}`'
    return f'`{default:g}`' if isinstance(default, float) else f'`{default}`'


def table(node: str) -> str:
    """Return the Markdown table of one node's declared parameters."""
    parameters = importlib.import_module(NODES[node]).PARAMETERS
    rows = ['| parameter | type | default | range | meaning |', '|---|---|---|---|---|']
    for name, (default, descriptor) in parameters.items():
        text = ' '.join(descriptor.description.split()).replace('|', '\\|')
        if descriptor.read_only and 'start-up' not in text:
            text += ' (read at start-up)'
        rows.append(f'| `{name}` | {_type(default)} | {_default(default)} | '
                    f'{_range(descriptor)} | {text} |')
    return '\n'.join(rows)


def refreshed(text: str) -> str:
    """Return `text` with every marked table made anew."""
    from flexbeam_sim.sim import outputs

    def fill(match):
        made = table(match.group(3)) if match.group(2) == 'parameters' else outputs.table()
        return f'{match.group(1)}\n{made}\n{match.group(4)}'
    return re.sub(r'(<!-- (parameters|outputs):(\w+) -->)\n(?:.*?\n)?(<!-- /\2:\3 -->)', fill,
                  text, flags=re.S)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0].strip())
    parser.add_argument('--check', action='store_true',
                        help='exit 1 if a file is out of date, write nothing')
    options = parser.parse_args(argv)
    stale = []
    for name in FILES:
        path = REPO / name
        text = path.read_text()
        new = refreshed(text)
        if new != text:
            stale.append(name)
            if not options.check:
                path.write_text(new)
    if options.check and stale:
        print(f'out of date: {", ".join(stale)}; '
              'run python -m flexbeam_sim.tools.parameter_tables')
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
