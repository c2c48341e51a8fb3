"""
The simulator without ROS: scene -> reset -> step(command) -> observation.

`Simulator` is what the `sim` node runs (the node is its ROS wiring) and
what a user without ROS steps in process:

    from flexbeam_sim import Simulator
    sim = Simulator(scene='thesis.yaml', publish_rate=1000.0)
    obs = sim.reset()
    while obs.time < 1.0:
        obs = sim.step(torque=0.05 * (0.5 - obs.hub_angle) - 0.03 * obs.hub_rate)

The settings are the node's parameters (sim/settings.py, with their
ranges); the drives, limits and refusals are the engine's
(sim/engine.py: a refused command raises `CommandRefused` and changes
nothing); the outputs are those of sim/outputs.py, handed to `sinks` at
the instants the node publishes them.  `step` is one lockstep control
period: take the command, advance 1 / publish_rate, return the state
there, as the node in lockstep does between two commands; with the same
commands both give the same messages, bit for bit.

For the node it also keeps the tick state machine: pacing against the
wall clock (sim/pacing.py), lockstep, pause and ~/step, stop_time, the
validity fault, and the swap of a model rebuilt beside the running one
(sim/rebuild.py).  Why it does not advance now is one text, `holding`.
"""
from __future__ import annotations

from dataclasses import dataclass
import logging
import math
import sys
import time

from flexbeam_sim.sim import jtc
from flexbeam_sim.sim import outputs as out
from flexbeam_sim.sim import rebuild
from flexbeam_sim.sim import settings as sim_settings
from flexbeam_sim.sim.engine import CommandRefused
from flexbeam_sim.sim.engine import Engine
from flexbeam_sim.sim.engine import RESET
from flexbeam_sim.sim.engine import TORQUE
from flexbeam_sim.sim.engine import TRAJECTORY
from flexbeam_sim.sim.engine import VELOCITY
from flexbeam_sim.sim.pacing import BATCH_BUDGET
from flexbeam_sim.sim.pacing import Pacer
from flexbeam_sim.sim.schedule import OutputSchedule
from flexbeam_sim.sim.sensors import Measurement
from flexbeam_sim.sim.status import Settings as StatusSettings
from flexbeam_sim.sim.status import StatusReport

__all__ = ['Simulator', 'Observation', 'SettingsError', 'CommandRefused', 'LateCommand']

# Settings whose change moves the pacer's anchor (the pace itself changes); other
# changes, and a rebuilt model, leave it, so a stall shows in the pacing figures.
PACE_SETTINGS = ('real_time_factor', 'stop_time', 'lockstep')


class SettingsError(ValueError):
    """Settings the simulator cannot start with; the message says why."""


class LateCommand(CommandRefused):
    """Lockstep: a command that answers a state no longer offered (one before a reset)."""


@dataclass(frozen=True)
class Observation:
    """The state at the end of a step: what joint_states and tip/deflection carry."""

    time: float             # simulation s
    stamp_ns: int           # the stamp of the outputs at that time
    hub_angle: float        # rad, as measured (the truth in a scene without sensors)
    hub_rate: float         # rad/s, as measured
    tip_deflection: float   # m, as measured
    hub_torque: float       # N m, over the last step
    truth: Measurement      # the true hub angle, rate and tip deflection
    fault: str | None       # why the model stopped (None while valid)


class _Log:
    """The default log: Python logging (the node passes its ROS logger's adapter)."""

    def __init__(self):
        self._logger = logging.getLogger('flexbeam_sim.sim')

    def info(self, text: str) -> None:
        self._logger.info(text)

    def warning(self, text: str, throttle: float = 0.0) -> None:
        self._logger.warning(text)

    def error(self, text: str) -> None:
        self._logger.error(text)


class Simulator:
    """
    The plant, its drive, its clock and its outputs (module docstring).

    `settings` (and keywords) are sim/settings.py's; `rebuilder` builds a
    changed model beside the running one; `clock` is the wall clock of the
    pacing (monotonic s); `origin_ns` the stamp of simulation time 0;
    `several_at_once` False steps every step plainly, as a recording node
    does (its resimulation repeats it bit for bit).
    """

    def __init__(self, settings: dict | None = None, *, rebuilder=None, clock=time.perf_counter,
                 origin_ns: int = 0, several_at_once: bool = True, **changes):
        values = sim_settings.complete({**(settings or {}), **changes})
        problem = sim_settings.check_values(values) or sim_settings.check(values)
        if problem is None:
            try:
                plant = sim_settings.build_plant(values)
            except ValueError as err:     # ParameterError included
                problem = str(err)
        if problem is not None:
            raise SettingsError(problem)
        self.settings = values
        self.engine = Engine(plant, sim_settings.limits(values), values['command_timeout'],
                             origin_ns)
        self.engine.several_at_once = several_at_once
        self.engine.reset_hint = 'reset()'   # how a user clears a fault (the node: its service)
        self.pacer = Pacer(clock)
        self._clock = clock     # the wall deadline of a batch, too
        self.rebuilder = rebuilder if rebuilder is not None else rebuild.Rebuilder()
        self.sinks = []         # f(output, stamp_ns, values) for every output published
        self.wanted = lambda name: bool(self.sinks)     # which outputs to compute at all
        self.on_fault = []      # f() when the model leaves its validity
        self.urgent = []        # f() when the diagnostics must tell at once (a failed build)
        self.before_tick = []   # f() before a tick advances (the node looks for new listeners)
        self.on_settings = []   # f() when the settings in effect change (a recording notes them)
        self.after_state = []   # f() after the state outputs of an instant went to the sinks
        self.log = _Log()
        self.report = StatusReport()
        self.rebuild_failure = ''     # why the last model change failed (ERROR until the next)
        self.set_back = None          # model settings to set back after a failed build
        self.paused = False
        self.step_budget = 0          # steps granted by ~/step while paused
        # lockstep (docs/realtime.md, "which command answers which state"): at most one
        # state is offered and unanswered at a time
        self.awaiting = False         # a state offered, its answer not taken yet
        self.late = 0                 # answers due to states no longer offered
        self.offer_pending = False    # the reset state waits for that late answer
        self.connected = False        # a controller is there
        self._ever_connected = False
        self.unpaired = 0             # commands that answered no offered state
        self._last = {}               # output name -> values last published (held after a fault)
        self.swap_held = False        # lockstep: the next period waits for the rebuild
        self._apply_settings()

    # -- the in-process API -----------------------------------------------------------
    @property
    def time(self) -> float:
        """Give the simulation time, s."""
        return self.engine.time

    def observation(self) -> Observation:
        """Return the state now, as the state outputs carry it."""
        engine = self.engine
        plant = engine.plant
        measured = engine.measurement()
        return Observation(engine.time, engine.stamp_ns(), measured.hub_angle, measured.hub_rate,
                           measured.tip_deflection, plant.hub_torque,
                           Measurement(plant.hub_angle, plant.hub_rate, plant.tip_deflection),
                           engine.fault)

    def start(self) -> Observation:
        """Publish every output at the present instant, as the node does when it starts."""
        self._publish_all()
        return self.observation()

    def reset(self, note=None) -> Observation:
        """
        Hub back to angle 0 at rest, beam undeformed, drive at rest; clears a fault.

        `note()` hears it before the outputs of the reset state go out.
        """
        self.engine.command(RESET)
        self._last.clear()
        self._apply_settings()
        if note is not None:
            note()
        if self.settings['lockstep'] and (self.awaiting or self.offer_pending):
            # the answer to the state offered before is on its way: it is refused as
            # late, then this state is offered (never two unanswered at once)
            self.late = 1 if self.awaiting and self.connected else self.late
            self.awaiting, self.offer_pending = False, True
        elif not self.settings['lockstep'] or self.connected:
            self._publish_all()
            self.awaiting = self.settings['lockstep']
        return self.observation()

    def step(self, velocity: float | None = None, torque: float | None = None,
             trajectory=None, stamp_ns: int = 0) -> Observation:
        """
        Take at most one command, advance one control period, return its end state.

        velocity (rad/s) or torque (N m) or trajectory (a JointTrajectory-like
        object, started at `stamp_ns`; 0 = now); none holds the drive.  A
        refused command raises CommandRefused and nothing moves.  At
        stop_time (if set) nothing moves either.
        """
        given = [(kind, value) for kind, value in ((VELOCITY, velocity), (TORQUE, torque),
                                                   (TRAJECTORY, trajectory)) if value is not None]
        if len(given) > 1:
            raise ValueError('step takes one command at a time: velocity, torque or trajectory')
        if given:
            self.engine.command(*given[0], stamp_ns)
        self._take_rebuild()
        count = self._until_stop(sys.maxsize)
        if count > 0 and self.engine.fault is not None:
            # stopped: the clock runs one period on, the outputs frozen
            self._hold(min(count, self.schedule.steps_to_stop(
                self.engine.time, self.engine.plant.time_step, True, False)))
        elif count > 0:
            self._advance(count, math.inf, period=True)
        return self.observation()

    # -- commands, as the node takes them ---------------------------------------------
    def command(self, kind: str, value=None, stamp_ns: int = 0, note=None) -> None:
        """
        Take a command in (the engine's rules), or refuse it; in lockstep it releases a period.

        `note(accepted, reason)` hears the outcome before anything moves
        (a recording writes the command at the instant it takes effect).
        In lockstep only the answer to the state offered releases a period;
        the answer to a state before a reset is refused as late
        (LateCommand), and any other command is taken but releases nothing.
        """
        answer = kind in (VELOCITY, TORQUE) and self.settings['lockstep']
        if answer and self.late:
            self.late -= 1
            self.unpaired += 1
            reason = ('lockstep: late, it answers the state before a reset '
                      f'({self.engine.reset_hint}); the reset state is offered now')
            if note is not None:
                note(False, reason)
            if not self.late and self.offer_pending:
                self._offer_reset_state()
            raise LateCommand(reason)
        try:
            self.engine.command(kind, value, stamp_ns)
        except CommandRefused as err:
            if note is not None:
                note(False, str(err))
            raise
        if note is not None:
            note(True, '')
        if answer and self.awaiting:
            self.awaiting = False       # the next period starts now
            self.tick()
        elif answer and self.connected:
            self.unpaired += 1          # no state offered: it only sets the drive

    def connect(self) -> None:
        """
        Lockstep: a controller is there; offer it the state and wait for its answer.

        The first time, every output at the present instant; after a
        controller left (`disconnect`), the state still awaiting an answer
        again, so that a new controller picks the loop up.
        """
        self.connected = True
        self.late = 0
        if self.offer_pending or not self._ever_connected:
            self._ever_connected = True
            self._offer_reset_state()
        elif self.awaiting:
            self._publish(True, False, False)

    def disconnect(self) -> None:
        """Lockstep: the controller left; the answers it owed will not come."""
        self.connected = False
        self.late = 0

    def _offer_reset_state(self) -> None:
        self.offer_pending = False
        self._publish_all()
        self.awaiting = True

    def pause(self, paused: bool) -> None:
        self.paused = bool(paused)
        self.step_budget = 0
        self.pacer.reanchor(self.engine.time)

    def grant(self, steps: int) -> bool:
        """While paused, allow `steps` more model steps (~/step); False if not paused."""
        if not self.paused:
            return False
        self.step_budget += int(steps)
        return True

    @property
    def holding(self) -> str:
        """Say why the simulation does not advance now ('' if it does)."""
        if self.paused and self.step_budget <= 0:
            return 'paused (~/pause)'
        if self.settings['lockstep']:
            if not self.connected:
                return 'lockstep: waiting for a controller'
            if self.swap_held:
                return 'lockstep: waiting for the model rebuild'
            if self.awaiting:
                return 'lockstep: waiting for the next command'
            if self.offer_pending:
                return 'lockstep: waiting for the answer to the state before the reset'
        return ''

    @property
    def idle(self) -> bool:
        """
        Tell whether nothing moves until something happens outside: a command, a call, a peer.

        Then a node need not tick (it waits for the event); a build
        being made beside the running model is not idle (its swap is looked
        for at the ticks).
        """
        if self.rebuilder.wanted is not None:
            return False
        if self.holding:
            return True
        stop = self.settings['stop_time']
        return stop > 0 and self._until_stop(1) == 0

    # -- the tick of a node -------------------------------------------------------------
    def tick(self) -> None:
        """Advance as far as is due on the wall clock now (the node's stepping timer)."""
        self._take_rebuild()        # between steps: a finished build takes over here
        engine, s = self.engine, self.settings
        for look in self.before_tick:
            look()
        if self.holding:
            self.pacer.reanchor(engine.time)    # no backlog accrues while held
            return
        dt, rtf = engine.plant.time_step, s['real_time_factor']
        if engine.fault is not None:
            # stopped: the clock and the frozen outputs go on, in real time at factor 0
            rtf = rtf or 1.0
            held = self.pacer.due(engine.time, dt, rtf, s['stop_time'])
            if held > 0:
                self._hold(held)
                self.pacer.settle(engine.time, dt, rtf)
            return
        due = self.pacer.due(engine.time, dt, rtf, s['stop_time'])
        if self.paused:
            due = min(due, self.step_budget)
        if due <= 0:
            return
        self._advance(due, self._clock() + BATCH_BUDGET)
        if engine.fault is None:
            dropped = self.pacer.settle(engine.time, dt, rtf)
            if dropped:
                self.log.warning(
                    f'cannot keep up with real-time factor {rtf:g}: dropped {dropped:.3f} s '
                    f'of simulation time (see diagnostics)', throttle=5.0)
        self._take_rebuild()        # lockstep: a period that just ended swaps here

    def _until_stop(self, count: int) -> int:
        stop = self.settings['stop_time']
        if stop > 0:
            dt = self.engine.plant.time_step
            count = min(count, max(0, int((stop - self.engine.time) / dt + 1e-6)))
        return count

    def _advance(self, count: int, deadline: float, period: bool = False) -> None:
        """
        Take up to `count` steps, one stop to the next (sim/schedule.py).

        Each call to the engine ends at a stop (or at `count`), so it can
        take the steps between as one product; the wall deadline is looked
        at only there, so a run at real_time_factor 0 cuts the same calls
        every time.  `period`: stop at the end of the control period.
        """
        engine = self.engine
        dt = engine.plant.time_step
        clock = self._clock
        state, marker = self._landing(period)
        lockstep = period or self.settings['lockstep']
        while count > 0:
            steps = min(count, self.schedule.steps_to_stop(engine.time, dt, state, marker))
            start = engine.clock_step
            if not engine.advance(steps):
                # the steps before the one that left validity were valid
                self._publish_clock(start, engine.clock_step - 1)
                self.step_budget = 0
                self.pacer.reanchor(engine.time)    # the clock runs on from here (`_hold`)
                for hear in self.on_fault:
                    hear()
                return
            count -= steps
            if self.paused:
                self.step_budget -= steps
            if self._publish_due(start) and lockstep:
                self.awaiting = not period
                return
            if clock() > deadline:
                return

    def _hold(self, count: int) -> None:
        """
        After a fault: `count` steps of the clock, the outputs at their instants, frozen.

        What they carry is what they carried last (the step that left
        validity is not published); nothing is computed, so every instant
        is a stop.
        """
        engine = self.engine
        dt = engine.plant.time_step
        marker = math.isfinite(self.schedule.marker_period)
        while count > 0:
            steps = min(count, self.schedule.steps_to_stop(engine.time, dt, True, marker))
            start = engine.clock_step
            engine.hold(steps)
            count -= steps
            self._publish_due(start)

    def _landing(self, period: bool) -> tuple[bool, bool]:
        """
        Which output instants (state, marker) a batch must stop at.

        Those of an output someone takes; the others are only rescheduled
        where the batch lands, so they do not cut a held stretch into more
        products.  With neither taken and no products to take (the engine
        steps one by one), the state instants, so that the wall deadline
        is looked at as often as when the state is taken.
        """
        wanted = self.wanted
        landing = (period or self.settings['lockstep']
                   or any(wanted(o.name) for o in out.STATE_OUTPUTS),
                   wanted('beam/marker'))
        if not any(landing) and not self.engine.takes_products:
            return True, False
        return landing

    # -- outputs ------------------------------------------------------------------------
    def _emit(self, output: out.Output, stamp_ns: int, values: tuple) -> None:
        self._last[output.name] = values
        for sink in self.sinks:
            sink(output, stamp_ns, values)

    def _publish_due(self, start: int) -> bool:
        """
        Publish what is due after a call that started at step `start`.

        First /clock at each of its instants the call passed, then the
        outputs of the step it stopped at; True if the state outputs were due.
        """
        engine = self.engine
        self._publish_clock(start, engine.clock_step)
        state, marker = self.schedule.due(engine.time, engine.plant.time_step)
        if state or marker:
            self._publish(state, marker, False)
        return state

    def _publish_clock(self, start: int, end: int) -> None:
        """Publish /clock at each of its instants in steps (start, end]."""
        engine = self.engine
        steps = self.schedule.clock_steps(start, end, engine.plant.time_step, engine.time_at)
        if self.wanted('/clock'):
            clock = out.BY_NAME['/clock']
            for step in steps:
                self._emit(clock, engine.stamp_ns(step), ())

    def _publish_all(self) -> None:
        """Publish every output now (at start-up and after a reset)."""
        self._publish(True, math.isfinite(self.schedule.marker_period), True)

    def _publish(self, state: bool, marker: bool, clock: bool) -> None:
        engine, wanted, schedule = self.engine, self.wanted, self.schedule
        ns = engine.stamp_ns()
        due = {out.CLOCK: clock, out.STATE: state, out.MARKER: marker}
        at = out.Instant(engine, self.settings['beam_segments'])
        frozen = self._last if engine.fault is not None else {}
        for output in out.OUTPUTS:
            if due.get(output.rate) and wanted(output.name) and output.present(engine):
                values = frozen.get(output.name)
                if values is None:
                    values = output.read(at) if output.read is not None else ()
                self._emit(output, ns, values)
        if clock:
            schedule.clock_sent(engine.time)
        if state:
            engine.mark_interval()      # the next state instant's means start here
            schedule.state_sent(engine.time)
            for hear in self.after_state:
                hear()      # the action's feedback and outcome (nodes/control_interfaces.py)
        if marker:
            schedule.marker_sent(engine.time)

    def statuses(self) -> list:
        """Give the clock, drive and model parts of the diagnostics (made by sim/status.py)."""
        s = self.settings
        wanted = self.rebuilder.wanted
        return self.report.statuses(self.engine, self.pacer, StatusSettings(
            s['real_time_factor'], s['stop_time'], s['publish_rate'], s['scene'],
            self.engine.reset_hint, self.holding,
            rebuild.describe(wanted.settings) if wanted is not None else '',
            self.rebuilder.seconds_wanted(), self.rebuild_failure, s['accuracy_target'],
            # a geometrically exact beam has what the linear one leaves out
            0.0 if self.engine.plant.scene.effects.large_deflection
            else sim_settings.linear_limit(s['accuracy_target'])))

    # -- settings at run time -----------------------------------------------------------
    def check_change(self, changed: dict) -> str | None:
        """Say why a change of settings is refused (None if it is not): cheap checks only."""
        for name in sim_settings.STARTUP_ONLY:
            if name in changed and changed[name] != self.settings[name]:
                return f'{name} is read at start-up; restart the node to change it'
        if 'scene' in changed and changed['scene'] != self.settings['scene'] \
                and not self.settings['allow_scene_change']:
            return 'scene changes at run time are locked (allow_scene_change is false)'
        target = self._target_settings()
        candidate = {**target, **changed}
        problem = sim_settings.check(candidate)
        if problem is None and sim_settings.model_changed(target, candidate) \
                and sim_settings.model_changed(self.settings, candidate):
            problem = rebuild.check(candidate)     # the scene and a probe of the plant
        return problem

    def change(self, changed: dict) -> None:
        """
        Apply a change `check_change` allowed: a model change is built beside the running model.

        The other settings take effect now; the model's when it is swapped in.
        """
        target = self._target_settings()
        candidate = {**target, **changed}
        if not sim_settings.model_changed(self.settings, candidate):
            if self.rebuilder.wanted is not None:
                self.rebuilder.cancel()
                self.swap_held = False
                self.log.info('model change withdrawn: back to the running model')
        elif sim_settings.model_changed(target, candidate) or self.rebuilder.wanted is None:
            self._request_rebuild(candidate)
        deferred = sim_settings.model_keys(self.settings, candidate)
        self.settings.update({k: v for k, v in changed.items() if k not in deferred})
        self._apply_settings(reanchor=bool(set(PACE_SETTINGS) & set(changed)))
        for hear in self.on_settings:
            hear()      # the settings in effect from now

    def take_set_back(self) -> dict | None:
        """After a failed build: the model settings to set back to the running model's, once."""
        values, self.set_back = self.set_back, None
        if not values or self.rebuilder.wanted is not None:
            return None     # a newer change is on its way: it says what is wanted
        return values

    def _target_settings(self) -> dict:
        """Give the settings in effect, with the model of the wanted build (if any)."""
        wanted = self.rebuilder.wanted
        if wanted is None:
            return dict(self.settings)
        keys = sim_settings.model_keys(self.settings, wanted.settings)
        return {**self.settings, **{k: wanted.settings[k] for k in keys}}

    def _request_rebuild(self, settings: dict) -> None:
        self.rebuilder.request(settings, self.engine.time)
        self.rebuild_failure = ''
        if self.settings['lockstep'] and (self.awaiting or self.offer_pending
                                          or not self.connected):
            self.swap_held = True         # between periods: the next one waits for it
        self.log.info(f'rebuilding the model beside the running one: {rebuild.describe(settings)} '
                      f'(asked at t = {self.engine.time:.6f} s)')

    def _take_rebuild(self) -> None:
        """Swap a finished build in, between steps."""
        if self.rebuilder.wanted is None:
            return
        lockstep = self.settings['lockstep'] and self.connected
        if lockstep and not (self.awaiting or self.swap_held or self.offer_pending):
            return          # within a control period: it swaps at the period's end
        built = self.rebuilder.take()
        if built is None:
            if lockstep:
                self.swap_held = True    # the next period waits for the build
            return
        self.swap_held = False
        wanted = built.request.settings
        keys = sim_settings.model_keys(self.settings, wanted)
        engine = self.engine
        if built.plant is None:
            self.rebuild_failure = f'{rebuild.describe(wanted)}: {built.error}'
            self.set_back = {k: self.settings[k] for k in keys if wanted[k] != self.settings[k]}
            self.log.error(
                f'the model change failed after {built.seconds:.3f} s in the worker: '
                f'{self.rebuild_failure}. The running model goes on '
                f'(N = {engine.plant.grid_points}, method {engine.plant.method}); '
                f"its parameters are set back: {', '.join(sorted(self.set_back))}")
            for hear in self.urgent:
                hear()      # at once: the next report may be a second away
            return
        swap_started = time.perf_counter()
        engine.replace_plant(built.plant, built.physics)
        self.settings.update({k: wanted[k] for k in keys})
        self._apply_settings(reanchor=False)   # a stall must show in the pacing figures
        swap = time.perf_counter() - swap_started
        p = engine.plant
        self.log.info(
            f'rebuilt the model: N = {p.grid_points}, dt = {p.time_step:g} s, '
            f'method {p.method}, scene {self.settings["scene"]}; built in '
            f'{built.seconds:.3f} s beside the running model (asked at t = '
            f'{built.request.sim_time:.6f} s), took effect at t = {engine.time:.6f} s '
            f'(the swap took {swap * 1e3:.1f} ms)')
        self.log.info(f'command limits: {engine.derived.describe()}')
        self.warn_about_scene()
        for hear in self.on_settings:
            hear()      # resimulation swaps at this instant

    def warn_about_scene(self) -> None:
        for warning in self.engine.plant.scene.warnings:
            self.log.warning(f'scene {self.settings["scene"]}: {warning}')

    def _apply_settings(self, reanchor: bool = True) -> None:
        s, engine = self.settings, self.engine
        engine.limits = sim_settings.limits(s)
        engine.timeout = s['command_timeout']
        engine.jtc_options = jtc.options_of(s)
        self.schedule = OutputSchedule(
            1.0 / s['publish_rate'], 1.0 / s['marker_rate'] if s['marker_rate'] > 0 else math.inf,
            1.0 / s['clock_rate'])
        self.schedule.restart(engine.time)
        if not s['lockstep']:
            self.awaiting = self.swap_held = self.offer_pending = False
            self.late = 0
        if reanchor:
            self.pacer.reanchor(engine.time)
