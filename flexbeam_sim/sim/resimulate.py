"""
Resimulation: rerun a recorded `sim` run through the same engine, and compare.

No ROS here: the caller (replay's ``--resimulate``) reads the recording and
passes in its parameter records and its messages, already deserialized (the
messages are read field by field).  How it works:

- The plant is built from the first parameter record exactly as the node
  built it (`settings.build_plant`), and the engine gets the recorded clock
  origin, limits and timeout.
- Messages come in log-time order.  Before each one the engine steps up to
  its log time.  A recorded command (log time = the simulation time it took
  effect) goes through `Engine.command`, the very acceptance the node ran; a
  recorded ``reset`` clears a validity fault there as it did in the node.
- A parameter record applies once the simulation has reached its time and
  as many commands as were accepted before it have been fed (commands and
  changes at one instant keep their order).  It holds the settings in
  effect from then on: a model change rebuilt beside the running model
  (sim/rebuild.py) is recorded at the instant the node swapped it in, so
  the plant is replaced here at that step.
- Every recorded output (tip deflection, hub torque, joint state, as
  measured, and their truth/ topics when the scene has sensors) is
  compared with the engine's at its time; every recorded diagnostics message
  is compared on the model's validity, so a fault must happen at the same
  step in both.  While the model is stopped by a fault its clock runs on
  (`Engine.hold`) and each output is compared with what it carried last,
  as the node publishes it, until the recorded ``reset``; a recording that
  moves on meanwhile is a problem.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
import math
from pathlib import Path

from flexbeam_sim.sim import outputs as out
from flexbeam_sim.sim import settings as sim_settings
from flexbeam_sim.sim.engine import CommandRefused
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import JTC
from flexbeam_sim.sim.engine import RESET
from flexbeam_sim.sim.engine import TORQUE
from flexbeam_sim.sim.engine import TRAJECTORY
from flexbeam_sim.sim.engine import VELOCITY
from flexbeam_sim.sim.jtc import options_of

# relative topic name in the recording -> command kind
COMMAND_TOPICS = {'hub/cmd_velocity': VELOCITY, 'hub/cmd_torque': TORQUE,
                  'hub/trajectory': TRAJECTORY, 'reset': RESET,
                  'follow_joint_trajectory': JTC}
# the outputs compared: those that read the state (sim/outputs.py), and the diagnostics
COMPARED = tuple(o for o in out.STATE_OUTPUTS if o.message in out.FIELDS)
OUTPUT_TOPICS = tuple(o.name for o in COMPARED) + ('diagnostics',)


@dataclass(frozen=True)
class ParameterRecord:
    """The node's settings from one time on, as the recording holds them."""

    time_ns: int            # stamp from which they apply
    accepted_before: int    # commands accepted before they applied
    values: dict            # setting name -> value
    scene_path: str = ''    # the scene file the node resolved, if recorded
    origin_ns: int = 0      # stamp of simulation time 0


@dataclass
class Comparison:
    steps: int = 0
    outputs: int = 0          # recorded output messages compared
    commands: int = 0         # recorded commands fed to the model
    resets: int = 0           # of which resets
    faults: int = 0           # validity faults met (each needs a recorded reset to go on)
    parameter_changes: int = 0
    max_diff: dict = field(default_factory=lambda: {
        q: 0.0 for o in COMPARED for q in o.quantities})
    problems: list = field(default_factory=list)

    def report(self) -> str:
        lines = [f'resimulated {self.steps} steps, {self.commands} commands '
                 f'({self.resets} resets), {self.faults} validity faults, '
                 f'{self.parameter_changes} parameter changes; compared {self.outputs} outputs']
        width = max(len(k) for k in self.max_diff)
        lines += [f'  max |difference| {k:<{width}}  {v:.3g}' for k, v in self.max_diff.items()]
        lines += [f'  problem: {p}' for p in self.problems]
        return '\n'.join(lines)

    @property
    def largest(self) -> float:
        return max(self.max_diff.values())

    def differ(self, key: str, recorded: float, computed: float) -> None:
        d = abs(recorded - computed)
        if not d <= self.max_diff[key]:   # NaN counts as a difference
            self.max_diff[key] = d if math.isfinite(d) else math.inf


def _plant(record: ParameterRecord):
    path = record.scene_path if record.scene_path and Path(record.scene_path).exists() else ''
    return sim_settings.build_plant(record.values, path)


class Resimulation:
    """Feed it a recording's messages in log-time order with `feed`; read `result`."""

    def __init__(self, records: list[ParameterRecord]):
        first = records[0]
        self._changes = list(records[1:])
        self._settings = first.values
        self.engine = Engine(_plant(first), sim_settings.limits(first.values),
                             first.values['command_timeout'], first.origin_ns)
        self.engine.jtc_options = options_of(first.values)
        self.result = Comparison()
        self._last = {}           # topic -> values compared last (held after a fault)
        self._fault_time = 0.0
        self.stopped = False      # a difference that makes the rest meaningless

    def feed(self, topic: str, t_ns: int, msg) -> None:
        """Take one recorded message; `topic` is its relative name (see COMMAND_TOPICS)."""
        if self.stopped or not self._advance_to(t_ns):
            return
        if self.engine.stamp_ns() != t_ns:
            self.result.problems.append(f'{topic} at {t_ns} ns is not on the model time grid')
            return
        if topic in COMMAND_TOPICS:
            self._command(topic, t_ns, msg)
        else:
            self._compare(topic, t_ns, msg)

    def _advance_to(self, t_ns: int) -> bool:
        engine = self.engine
        while engine.stamp_ns() < t_ns:
            self._apply_due_changes()
            if engine.fault is not None:
                engine.hold(1)      # the node's clock ran on, the state frozen
                continue
            if not engine.step():
                self.result.faults += 1
                self._fault_time = engine.time
            self.result.steps += 1
        return True

    def _apply_due_changes(self) -> None:
        engine = self.engine
        while self._changes and self._changes[0].time_ns <= engine.stamp_ns() \
                and self._changes[0].accepted_before <= engine.accepted:
            record = self._changes.pop(0)
            if sim_settings.model_changed(self._settings, record.values):
                engine.replace_plant(_plant(record))
            self._settings = record.values
            engine.limits = sim_settings.limits(record.values)
            engine.timeout = record.values['command_timeout']
            engine.jtc_options = options_of(record.values)
            self.result.parameter_changes += 1

    def _command(self, topic, t_ns, msg) -> None:
        self._apply_due_changes()
        kind = COMMAND_TOPICS[topic]
        value = getattr(msg, 'data', msg)
        stamp_ns = 0
        if kind in (TRAJECTORY, JTC):
            stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        try:
            self.engine.command(kind, value, stamp_ns)
        except CommandRefused as err:
            self.result.problems.append(
                f'recorded command on {topic} at {t_ns} ns refused now: {err}')
            return
        self.result.commands += 1
        self.result.resets += kind == RESET

    def _compare(self, topic, t_ns, msg) -> None:
        engine, result = self.engine, self.result
        if topic == 'diagnostics':
            recorded = _validity(msg)
            if recorded is not None and recorded != (engine.fault or 'valid'):
                result.problems.append(f'validity at {t_ns} ns: recorded {recorded!r}, '
                                       f'resimulated {engine.fault or "valid"!r}')
            return
        result.outputs += 1
        output = out.BY_NAME[topic]
        if engine.fault is None or topic not in self._last:
            self._last[topic] = output.read(out.Instant(engine))
            if output.interval:
                engine.mark_interval()      # as the node's next reading began there
        computed = self._last[topic]      # after a fault, what it carried last
        recorded = out.FIELDS[output.message](msg)
        # the quantities compared (a JointState's beam joints follow them)
        count = len(output.quantities)
        if engine.fault is not None and tuple(recorded)[:count] != tuple(computed)[:count]:
            result.problems.append(
                f'the model left its validity at t = {self._fault_time:.6f} s ({engine.fault}), '
                f'but the recording runs on to {t_ns} ns without a reset')
            self.stopped = True
            return
        for quantity, value, mine in zip(output.quantities, recorded, computed):
            result.differ(quantity, value, mine)


def _validity(diagnostics) -> str | None:
    """Return the model status's 'validity' in a recorded diagnostics message, if any."""
    for status in diagnostics.status:
        if status.name.endswith(': model'):
            for kv in status.values:
                if kv.key == 'validity':
                    return kv.value
    return None


def resimulate(records: list[ParameterRecord], messages) -> Comparison:
    """Resimulate `messages`, (relative topic, log time ns, message) in log-time order."""
    run = Resimulation(records)
    for topic, t_ns, msg in messages:
        run.feed(topic, t_ns, msg)
        if run.stopped:
            break
    return run.result
