"""
Rebuilding the model beside the running one, and swapping it in between steps.

No ROS here.  A change of a model setting (`settings.model_keys`: scene,
grid_points, time_step, method, accuracy_target, and with an accuracy
target max_velocity and accuracy_horizon) rebuilds the plant.  At N = 2000
with the Hermite model that takes seconds (docs/robustness.md, item 2), so
the `sim` node splits it in two:

1. `check(settings)`, in the parameter callback: synchronous and cheap
   (tens of ms).  It loads the scene (bounded and fast: model/safe_yaml.py)
   and compiles a probe of the same plant: the same scene, method and time
   step on PROBE_CELLS cells of N's parity (N itself when N is smaller).
   That raises every ValueError the full build raises for the scene, the
   method, their combination, N's parity and the time step, so a change it
   refuses is refused by ``ros2 param set``, with the reason.  With an
   accuracy target the pick of method, grid and step is itself the costly
   part (seconds of eigenproblems, planning/accuracy.py): only the scene is
   checked here, the pick is made in the worker, and a target that no
   candidate meets is a failed build (below).
2. `Rebuilder.request(settings, sim_time)`: a worker thread builds the plant
   (`build`: the plant and its `engine.PhysicalLimits`, whose first mode is
   the costly part of `Engine.replace_plant`).  Meanwhile the running model
   steps and publishes and commands are taken as usual.
3. `Rebuilder.take()`, called by the step loop between steps, hands a
   finished build over, once.  The node swaps it in with
   `Engine.replace_plant` under its lock, logs how long the build took and
   the simulation time at which the new model took effect.  A recording
   writes the settings in effect at that instant (a ``parameters`` record
   with the swap's time), and resimulation swaps there: how long the build
   took changes nothing in a resimulation.

The rules:

- Newest wins.  A request while a build runs supersedes it: one worker runs
  at a time, the superseded build is discarded when it finishes (a thread
  cannot be stopped) and the worker goes on with the newest request, unless
  what it just built is the model the newest asks for.  A change back to
  the running model's settings withdraws the wanted build (`cancel`).
- A failed build (anything the worker raises; rare once `check` passed:
  memory, a singular matrix, an accuracy target that no candidate meets)
  hands over its reason instead of a plant.  The node keeps the running
  model, logs the reason, reports ERROR in the ``model`` status of its
  diagnostics until the next model change, and sets the model parameters
  back to what the running model was built from, so that ``ros2 param get``
  tells the truth.
- While a build is wanted the ``model`` status says so: ``rebuilding: N =
  2000, method hermite, time step 0.001 s, since 0.8 s``, at OK, at WARN once
  it has taken longer than SLOW_BUILD.  The parameters already show the
  requested values; the ``clock`` status shows the running model's.
- Free-running (any real_time_factor): the swap happens at the first
  step-loop tick after the build finished.  The pacer keeps its anchor
  across the swap, so a step loop that stalled shows in the pacing figures
  (overruns, dropped time, the longest stall) instead of being forgiven.
- Lockstep: the model is swapped only between control periods, at the end
  of one (its state published, before the next command's period starts), and
  a period does not start while a build is wanted: the node waits for it
  (``lockstep: waiting for the model rebuild``).  A controller in lockstep
  thus sees the same run however long the build takes.
"""
from __future__ import annotations

from dataclasses import dataclass
import threading
import time

from flexbeam_sim.model.plant import Plant
from flexbeam_sim.model.plant import VALIDITY_LIMIT
from flexbeam_sim.model.scene import load_scene
from flexbeam_sim.sim import settings as sim_settings
from flexbeam_sim.sim.engine import PhysicalLimits

PROBE_CELLS = 8       # cells of the probe plant `check` compiles (7 for an odd N)
SLOW_BUILD = 10.0     # wall s; a build that takes longer is reported at WARN


def probe_cells(grid_points: int) -> int:
    """Give the cells of the probe plant: N up to PROBE_CELLS, else as few of N's parity."""
    if grid_points <= PROBE_CELLS:
        return grid_points
    return PROBE_CELLS - grid_points % 2


def check(settings: dict, plant=Plant) -> str | None:
    """
    Say what is wrong with the model the settings describe (None if nothing), cheaply.

    The scene is loaded and a probe of the plant compiled (module
    docstring) by `plant` (Plant; tests count what it compiles); the full
    build is left to the worker.
    """
    try:
        scene = load_scene(settings['scene'])
        if settings['accuracy_target'] > 0.0:
            return None      # the pick is the costly part: the worker makes it
        plant(scene, probe_cells(settings['grid_points']), settings['time_step'],
              settings['method'])
    except ValueError as err:     # ParameterError included
        return str(err)
    return None


def build(settings: dict) -> tuple[Plant, PhysicalLimits]:
    """Build the plant the settings describe, and its physical limits (the worker's job)."""
    plant = sim_settings.build_plant(settings)
    return plant, PhysicalLimits.of(plant, VALIDITY_LIMIT)


def describe(settings: dict) -> str:
    """Name the model the settings ask for, in a few words."""
    if settings['accuracy_target'] > 0.0:
        return (f"accuracy_target {settings['accuracy_target']:g} (method, N and time step "
                f"picked for scene {settings['scene']})")
    return (f"N = {settings['grid_points']}, method {settings['method']}, "
            f"time step {settings['time_step']:g} s, scene {settings['scene']}")


@dataclass(frozen=True)
class Request:
    """A model asked for: its settings, and when (simulation s, wall s of `clock`)."""

    settings: dict
    sim_time: float
    asked: float


@dataclass(frozen=True)
class Built:
    """A finished build: the plant and its limits, or the reason it failed."""

    request: Request
    plant: Plant | None
    physics: PhysicalLimits | None
    error: str            # '' when it succeeded
    seconds: float        # wall seconds the build took in the worker


class Rebuilder:
    """
    Builds plants in a worker thread; the newest request wins (module docstring).

    `build(settings)` returns (plant, physics) or raises; `clock` is the
    wall clock in seconds (monotonic).  Tests pass their own of both.
    """

    def __init__(self, build=build, clock=time.monotonic):
        self._build = build
        self._clock = clock
        self._lock = threading.Lock()
        self._idle = threading.Condition(self._lock)
        self._wanted: Request | None = None     # the newest request not yet taken
        self._building: Request | None = None   # what the worker builds now
        self._done: Built | None = None         # the wanted request's finished build
        self.discarded = 0                      # builds superseded before they were taken

    @property
    def wanted(self) -> Request | None:
        """Give the newest model asked for and not taken yet (None: nothing to swap in)."""
        return self._wanted

    def request(self, settings: dict, sim_time: float) -> Request:
        """Ask for the model `settings` describe; any older request is superseded."""
        with self._lock:
            wanted = self._wanted = Request(dict(settings), sim_time, self._clock())
            if self._done is not None:
                self._done = None
                self.discarded += 1
            if self._building is None:
                self._building = wanted
                threading.Thread(target=self._work, args=(wanted,), name='flexbeam-rebuild',
                                 daemon=True).start()
            return wanted

    def cancel(self) -> None:
        """Withdraw the wanted model (a change back to the running one)."""
        with self._lock:
            self._wanted = None
            self._done = None

    def take(self) -> Built | None:
        """Hand over the wanted model's finished build, once; None while it is being built."""
        with self._lock:
            done, self._done = self._done, None
            if done is not None:
                self._wanted = None
            return done

    def seconds_wanted(self) -> float:
        """Wall seconds since the wanted model was asked for (0 if none)."""
        wanted = self._wanted
        return 0.0 if wanted is None else self._clock() - wanted.asked

    def wait(self, timeout: float | None = None) -> bool:
        """Wait until the worker is idle (tests, benchmarks); False on timeout."""
        with self._idle:
            return self._idle.wait_for(lambda: self._building is None, timeout)

    def _work(self, request: Request) -> None:
        while True:
            started = self._clock()
            plant = physics = None
            error = ''
            try:
                plant, physics = self._build(request.settings)
            except Exception as err:   # noqa: BLE001 - reported by the node, never raised there
                error = str(err) if isinstance(err, ValueError) and str(err) \
                    else f'{type(err).__name__}: {err}'
            seconds = self._clock() - started
            with self._lock:
                wanted = self._wanted
                if wanted is not None and (wanted is request or not sim_settings.model_changed(
                        request.settings, wanted.settings)):
                    self._done = Built(wanted, plant, physics, error, seconds)
                    wanted = None
                else:
                    self.discarded += 1
                if wanted is None:
                    self._building = None
                    self._idle.notify_all()
                    return
                self._building = request = wanted     # newest wins: build it next
