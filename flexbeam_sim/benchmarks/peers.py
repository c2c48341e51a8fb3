"""
Side by side with peer simulators: python -m flexbeam_sim.benchmarks.peers [--out docs/peers].

The thesis's aluminium beam (config/beam_thesis.yaml), clamped radially to a
hub whose angle is prescribed: the smoothed pulse (90 degrees in
te = 4.9807 s, half-cosine ramps of 0.05 s at both edges), observed for 8 s,
gravity off, in-plane bending.  Output: the tip's transverse deflection in
the rotating frame.

- MuJoCo: a 1D flexcomp (discrete elastic rod) clamped to a hinged hub whose
  state is prescribed every step;
- Exudyn: ANCF Cable2D elements whose first node is driven kinematically;
- ours: the Hermite element model ("hermite", the default) and the
  finite-difference schemes ("fd-staggered", "fd-ghost"), simple flexure
  against its exact solution, and with centrifugal stiffening (the
  fast_spin scene's effects) against the stiffened reference, like the peers.

Both peers are geometrically nonlinear, so they contain centrifugal
stiffening.  They are compared with the exact solution of the STIFFENED
linear model (our reference, computed here):

    rho A [v_tt - thetadot^2 v + (r0+x) thetaddot] + EI v'''' - (P v')' = 0,
    P(x) = rho A thetadot^2 int_x^L (r0+xi) dxi,

by a Galerkin expansion in cantilever modes, whose convergence with the
number of modes is checked and reported.  Our FD scheme simulates simple
flexure (no stiffening) and is compared with the exact solution of that
model (the same Galerkin code with the stiffening matrix off); the distance
between the two models on this maneuver is reported too.

Errors are the largest and RMS tip difference over the 8 s, relative to the
reference's peak; cost is wall time (time.perf_counter) per simulated second
and the real-time factor, all in the same run.  Peers are optional extras
(.ci/requirements-peers.txt); a missing one is skipped and said so.
"""
from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path
import platform
import sys
import time

from flexbeam_sim.model.effects import Effects
from flexbeam_sim.model.maneuvers import SmoothedPulse
from flexbeam_sim.model.methods import simulate
from flexbeam_sim.model.modal import ModalBeam
from flexbeam_sim.model.params import load_beam
from flexbeam_sim.paths import default_beam_file
import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

ROOT = Path(__file__).resolve().parents[2]
BEAM_FILE = default_beam_file()
ANGLE = math.pi / 2
FINAL_TIME = 4.9807        # s, the thesis's te
RAMP = 0.05                # s
END = 8.0                  # s observed
GRID = 1e-4                # s, the reference's output grid (interpolated to the runs' times)
MIN_SAMPLE_SHARE = 0.9     # of a run's steps, the samples it must give to be scored


# --------------------------------------------------------------------------- reference
class Reference:
    """
    Exact (converged Galerkin) solution of the linear in-plane model.

    With or without centrifugal stiffening; nondimensional inside, SI outside.
    """

    def __init__(self, beam, n_modes: int = 10, stiffening: bool = True, quad_points: int = 400):
        self.beam, self.nd = beam, beam.nondimensional()
        self.T = beam.time_scale
        self.modes = ModalBeam.build(self.nd, n_modes)
        x, w = np.polynomial.legendre.leggauss(quad_points)
        x, w = 0.5 * (x + 1.0), 0.5 * w
        r0 = self.nd.hub_radius
        p_hat = r0 * (1.0 - x) + 0.5 * (1.0 - x * x)      # int_x^1 (r0+xi) dxi
        phi, dphi = self.modes.shapes(x), self.modes.shapes(x, 1)
        self.mass = (phi * w) @ phi.T                        # = I (checked below)
        if stiffening:
            self.tension = (dphi * (w * p_hat)) @ dphi.T
        else:
            self.tension = np.zeros((n_modes, n_modes))
        self.load = (phi * w) @ (r0 + x)                     # = a_n
        self.n = n_modes
        self.profile = SmoothedPulse(ANGLE, FINAL_TIME / self.T, RAMP / self.T)

    def orthonormality_error(self) -> float:
        return float(np.max(np.abs(self.mass - np.eye(self.n))))

    def tip(self, t_si, rtol: float = 1e-10) -> np.ndarray:
        """Return the tip deflection (m) at the times t_si (s), sorted."""
        n, prof = self.n, self.profile
        w2 = self.modes.frequency ** 2
        soft = np.eye(n) - self.tension                      # thetadot^2 (I - G)
        a = self.load

        def rhs(t, y):
            q, qd = y[:n], y[n:]
            rate = prof.velocity(t)
            qdd = -w2 * q + rate * rate * (soft @ q) - a * prof.acceleration(t)
            return np.concatenate([qd, qdd])

        t_nd = np.asarray(t_si, dtype=float) / self.T
        edges = [0.0, prof.ramp, prof.final_time - prof.ramp, prof.final_time, t_nd[-1]]
        q = np.zeros((n, len(t_nd)))
        y = np.zeros(2 * n)
        max_step = 0.25 * 2 * math.pi / self.modes.frequency[-1]
        for k, (lo, hi) in enumerate(zip(edges[:-1], edges[1:])):
            last = k == len(edges) - 2
            inside = (t_nd >= lo) & ((t_nd <= hi) if last else (t_nd < hi))
            sol = solve_ivp(rhs, (lo, hi), y, method='DOP853', rtol=rtol, atol=1e-16,
                            dense_output=True, max_step=max_step)
            if not sol.success:
                raise RuntimeError(sol.message)
            if inside.any():
                q[:, inside] = sol.sol(t_nd[inside])[:n]
            y = sol.y[:, -1].copy()
        return self.beam.length * (self.modes.tip @ q)


def errors(tip, t, ref_t, ref_tip, step: float):
    """
    Return the largest and RMS difference from the reference, over every sample of the run.

    The reference (a cubic spline through its grid) is taken at the run's
    own times, so a peer whose samples fall off the grid (an adaptive step)
    is scored on all of them; relative to the reference's peak (over the
    whole 8 s).  A run of `step` s that gives fewer than MIN_SAMPLE_SHARE of
    its steps' samples is refused: a handful of samples hides the error.
    """
    t, tip = np.asarray(t, dtype=float), np.asarray(tip, dtype=float)
    expected = int(round(END / step))
    if len(t) < MIN_SAMPLE_SHARE * expected:
        raise ValueError(f'{len(t)} samples of the {expected} a {step:g} s step gives over '
                         f'{END:g} s: too few to score (at least {MIN_SAMPLE_SHARE:.0%})')
    if t.min() < ref_t[0] - 1e-9 or t.max() > ref_t[-1] + 1e-9:
        raise ValueError(f'sample times {t.min():g} to {t.max():g} s lie outside the reference '
                         f'span {ref_t[0]:g} to {ref_t[-1]:g} s')
    diff = tip - CubicSpline(ref_t, ref_tip)(np.clip(t, ref_t[0], ref_t[-1]))
    scale = float(np.max(np.abs(ref_tip)))
    if not np.all(np.isfinite(diff)):
        return math.inf, math.inf
    return float(np.max(np.abs(diff)) / scale), float(np.sqrt(np.mean(diff ** 2)) / scale)


# --------------------------------------------------------------------------- ours
def run_fd(beam, grid_points: int, dt: float, method: str = 'fd-staggered',
           stiffening: bool = False):
    """
    Run our FD scheme.

    Simple flexure, or with centrifugal stiffening (the fast_spin scene's effects).
    """
    nd, T = beam.nondimensional(), beam.time_scale
    profile = SmoothedPulse(ANGLE, FINAL_TIME / T, RAMP / T)
    effects = Effects(centrifugal_stiffening=stiffening)
    start = time.perf_counter()
    sol = simulate(nd, profile, END / T, method, grid_points=grid_points, time_step=dt / T,
                   effects=effects)
    wall = time.perf_counter() - start
    t = sol.t * T
    return t, sol.tip_deflection * beam.length, wall


# --------------------------------------------------------------------------- Exudyn
def run_exudyn(beam, elements: int, dt: float, relative_tolerance: float = 1e-5,
               profile=None, end: float = END, residual_mode: int | None = None,
               modified_newton: bool = True):
    """
    Run Exudyn on ANCF Cable2D elements.

    Node 0 follows the hub rim and the hub's direction (four coordinate
    constraints with offset user functions).  `profile` (SI; None: this
    module's maneuver) is the hub angle, observed to `end` s;
    `residual_mode` Exudyn's newton.residualMode (None: its default); full
    Newton (`modified_newton` False) where the modified one fails (fine
    grids at short steps).
    """
    import exudyn as exu
    from exudyn.itemInterface import CoordinateConstraint
    from exudyn.itemInterface import MarkerNodeCoordinate
    from exudyn.itemInterface import NodePoint2DSlope1
    from exudyn.itemInterface import NodePointGround
    from exudyn.itemInterface import ObjectANCFCable2D
    from exudyn.itemInterface import SensorNode
    prof = SmoothedPulse(ANGLE, FINAL_TIME, RAMP) if profile is None else profile
    L, r0 = beam.length, beam.hub_radius
    ell = L / elements
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    nodes = [mbs.AddNode(NodePoint2DSlope1(referenceCoordinates=[r0 + i * ell, 0.0, 1.0, 0.0]))
             for i in range(elements + 1)]
    for i in range(elements):
        mbs.AddObject(ObjectANCFCable2D(massPerLength=beam.density * beam.area,
                                        bendingStiffness=beam.youngs_modulus * beam.second_moment,
                                        axialStiffness=beam.youngs_modulus * beam.area,
                                        length=ell, nodeNumbers=[nodes[i], nodes[i + 1]]))
    ground = mbs.AddNode(NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    m_ground = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=ground, coordinate=0))
    drives = (lambda t: r0 * math.cos(prof.angle(t)) - r0, lambda t: r0 * math.sin(prof.angle(t)),
              lambda t: math.cos(prof.angle(t)) - 1.0, lambda t: math.sin(prof.angle(t)))
    for k, f in enumerate(drives):
        marker = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=k))

        def follow(mbs, t, item, offset, f=f):
            return f(t)

        mbs.AddObject(CoordinateConstraint(markerNumbers=[m_ground, marker],
                                           offsetUserFunction=follow))
    sensor = mbs.AddSensor(SensorNode(nodeNumber=nodes[-1], storeInternal=True,
                                      outputVariableType=exu.OutputVariableType.Position))
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.timeIntegration.numberOfSteps = int(round(end / dt))
    ss.timeIntegration.endTime = end
    ss.timeIntegration.verboseMode = 0
    ss.timeIntegration.newton.relativeTolerance = relative_tolerance
    if residual_mode is not None:
        ss.timeIntegration.newton.residualMode = residual_mode
    ss.timeIntegration.newton.useModifiedNewton = modified_newton
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = dt
    start = time.perf_counter()
    exu.SolveDynamic(mbs, ss)
    wall = time.perf_counter() - start
    data = np.asarray(mbs.GetSensorStoredData(sensor))
    theta = prof.angle(data[:, 0])
    tip = -data[:, 1] * np.sin(theta) + data[:, 2] * np.cos(theta)
    # every sample, where the adaptive steps put it (errors interpolates the reference)
    t, first = np.unique(data[:, 0], return_index=True)
    return t, tip[first], wall


# --------------------------------------------------------------------------- MuJoCo
def mujoco_spacing(beam, elements: int, setup: str):
    """
    Return the edge length and the position of point 0.

    The pinned first edge imposes zero slope at its MIDPOINT, so the clamp
    sits half an edge inside the pinned edge: with point 1 on the rim
    ("rim-clamp", "defaults") the rod is effectively l/2 longer and its first
    frequency ~ (1 - 1/N) low.  "careful"/"box" centre the pinned edge on the
    rim: points at r0 + (k - 1/2) l, k = 0..N+1, l = L/(N + 1/2), tip at r0 + L.
    """
    L, r0 = beam.length, beam.hub_radius
    if setup in ('careful', 'box'):
        ell = L / (elements + 0.5)
        return ell, r0 - 0.5 * ell
    ell = L / elements
    return ell, r0 - ell


def mujoco_xml(beam, elements: int, dt: float, setup: str) -> str:
    """
    Return the MJCF of the rod as a flexcomp dim=1 clamped in the hub.

    Its first edge (points 0, 1) is pinned inside the hub body, point 1 at
    the rim: a clamp.

    setup "careful": pinned edge centred on the rim (see mujoco_spacing),
    circle section of the radius whose pi r^4/4 is the beam's in-plane I
    (the plane problem sees only that one), integrator "discrete" (the docs'
    recommendation for rods), masses corrected after compiling (see
    mujoco_model).
    setup "box": the real rectangular section via section="box",
    sectionsize = half of (b, h), else as careful.
    setup "rim-clamp": as careful but point 1 (not the pinned edge's midpoint)
    on the rim, the obvious way to write it.
    setup "defaults": what the documentation gives when only the physics
    is filled in: young = E, the default circle section with the default
    flexcomp radius (0.005 m), flexcomp mass = the beam's mass (divided
    equally over the points), the default integrator (Euler) and solref.
    """
    r0 = beam.hub_radius
    ell, first = mujoco_spacing(beam, elements, setup)
    count = elements + 2
    center = first + 0.5 * (count - 1) * ell
    second_moment = beam.second_moment
    if setup == 'defaults':
        mass = beam.mass
        section = f'young="{beam.youngs_modulus}"'
        radius = ''
        integrator = ''
    else:
        mass = beam.density * beam.area * ell * count     # overwritten per body anyway
        integrator = 'integrator="discrete"'
        if setup == 'box':
            b, h = beam.thickness, beam.height
            section = (f'young="{beam.youngs_modulus}" poisson="0.33" section="box" '
                       f'sectionsize="{0.5 * b} {0.5 * h}"')
            radius = ''
        else:
            r = (4.0 * second_moment / math.pi) ** 0.25
            section = f'young="{beam.youngs_modulus}" poisson="0.33"'
            radius = f'radius="{r}"'
    return f"""<mujoco model="flexbeam_peer">
  <option timestep="{dt}" {integrator} gravity="0 0 0"/>
  <worldbody>
    <body name="hub">
      <joint name="hub" type="hinge" axis="0 0 1" armature="1e6"/>
      <geom type="cylinder" size="{r0} 0.01" mass="1" contype="0" conaffinity="0"/>
      <flexcomp name="B" type="grid" dim="1" count="{count} 1 1" spacing="{ell} 1 1"
                pos="{center} 0 0" mass="{mass}" {radius}>
        <pin id="0 1"/>
        <edge equality="true"/>
        <contact contype="0" conaffinity="0" selfcollide="none"/>
        <elasticity {section}/>
      </flexcomp>
    </body>
  </worldbody>
</mujoco>"""


def mujoco_model(beam, elements: int, dt: float, setup: str):
    import mujoco
    m = mujoco.MjModel.from_xml_string(mujoco_xml(beam, elements, dt, setup))
    tip_body = m.body(f'B_{elements + 1}').id
    if setup != 'defaults':
        # lumped masses of the continuum: rho A ell per interior point, half at the tip
        # (flexcomp divides its mass equally over all points, pinned ones included)
        ell, _ = mujoco_spacing(beam, elements, setup)
        point_mass = beam.density * beam.area * ell
        for i in range(2, elements + 2):
            share = 0.5 if i == elements + 1 else 1.0
            m.body_mass[m.body(f'B_{i}').id] = point_mass * share
        # stiff edge equality (inextensible rod): time constant at the 2-step floor
        m.eq_solref[:, 0] = 2.0 * dt
    return m, tip_body


def run_mujoco(beam, elements: int, dt: float, setup: str = 'careful'):
    """
    Run MuJoCo with the hub on a hinge with a huge armature.

    Every step the hub's angle and rate are set to the profile's and the
    torque that gives the next rate is applied, so the hub follows the
    profile whatever the rod does.
    """
    import mujoco
    prof = SmoothedPulse(ANGLE, FINAL_TIME, RAMP)
    m, tip_body = mujoco_model(beam, elements, dt, setup)
    d = mujoco.MjData(m)
    steps = int(round(END / dt))
    times = np.arange(steps + 1) * dt
    theta, rate = prof.angle(times), prof.velocity(times)
    push = 1e6 * np.diff(rate) / dt
    hub_q, hub_v = m.jnt_qposadr[0], m.jnt_dofadr[0]
    tip = np.empty(steps + 1)
    tip[0] = 0.0
    start = time.perf_counter()
    for j in range(steps):
        d.qpos[hub_q] = theta[j]
        d.qvel[hub_v] = rate[j]
        d.qfrc_applied[hub_v] = push[j]
        mujoco.mj_step(m, d)
        x, y = d.xpos[tip_body, 0], d.xpos[tip_body, 1]
        th = d.qpos[hub_q]
        tip[j + 1] = -x * math.sin(th) + y * math.cos(th)
    wall = time.perf_counter() - start
    warnings = {name: int(d.warning[int(getattr(mujoco.mjtWarning, name))].number)
                for name in ('mjWARN_BADQACC', 'mjWARN_BADQPOS', 'mjWARN_BADQVEL')}
    bad = {k: v for k, v in warnings.items() if v}
    if bad:
        tip[:] = np.nan    # MuJoCo reset the state: the run diverged
    return times, tip, wall, (f'diverged, MuJoCo warnings {bad}' if bad else '')


# --------------------------------------------------------------------------- driver
def configurations(quick: bool):
    if quick:
        return ([('ours FD', 'fd-staggered', 12, 1e-3),
                 ('ours FD', 'fd-staggered+stiffening', 12, 1e-3),
                 ('ours Hermite', 'hermite+stiffening', 12, 4e-3)],
                [('Exudyn', 'ANCF Cable2D', n, dt) for n, dt in ((8, 2e-3),)],
                [('MuJoCo', 'careful', n, dt) for n, dt in ((10, 1e-3),)])
    fd = [('ours FD', 'fd-staggered', n, dt) for n in (8, 12, 20, 40) for dt in (2e-3, 1e-3, 5e-4)]
    fd += [('ours FD', 'fd-ghost', n, dt) for n in (8, 12, 20, 40) for dt in (2e-3, 1e-3)]
    fd += [('ours FD', 'fd-staggered+stiffening', n, dt) for n in (20, 40, 80)
           for dt in (2e-3, 1e-3)]
    fd += [('ours Hermite', 'hermite', n, dt) for n in (5, 10, 20) for dt in (4e-3, 2e-3, 1e-3)]
    fd += [('ours Hermite', 'hermite+stiffening', n, dt) for n in (8, 10, 12, 20)
           for dt in (4e-3, 2e-3, 1e-3)]
    ex = [('Exudyn', 'ANCF Cable2D', n, dt) for n in (4, 8, 16) for dt in (2e-3, 1e-3)]
    mj = [('MuJoCo', 'careful', n, dt) for n in (10, 20, 40) for dt in (1e-3, 1e-4)]
    mj += [('MuJoCo', 'rim-clamp', n, 1e-4) for n in (10, 40)]
    mj += [('MuJoCo', 'box', 40, 1e-4)]
    mj += [('MuJoCo', 'defaults', n, 2e-3) for n in (10, 40)]
    mj += [('MuJoCo', 'defaults', 40, 1e-4)]
    return fd, ex, mj


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--out', default=str(ROOT / 'docs' / 'peers'))
    parser.add_argument('--quick', action='store_true', help='one configuration each (smoke test)')
    parser.add_argument('--modes', type=int, default=10, help='modes of the reference')
    parser.add_argument('--only', nargs='+', choices=('ours', 'Exudyn', 'MuJoCo'),
                        help='run only these simulators (a smaller table, e.g. to rerun one)')
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    beam = load_beam(BEAM_FILE)
    t_ref = np.arange(int(round(END / GRID)) + 1) * GRID

    def log(msg):
        print(msg, flush=True)

    # reference and its convergence in the number of modes
    log('reference: stiffened Galerkin, convergence in the number of modes')
    conv = {}
    for n in sorted({6, 8, args.modes, args.modes + 2, args.modes + 4}):
        start = time.perf_counter()
        ref = Reference(beam, n, stiffening=True)
        conv[n] = (ref.tip(t_ref), time.perf_counter() - start, ref.orthonormality_error())
        log(f'  {n} modes: peak {np.max(np.abs(conv[n][0])) * 1e3:.4f} mm ({conv[n][1]:.1f} s)')
    ref_tip = conv[args.modes][0]
    finest = max(conv)
    peak_ref = float(np.max(np.abs(ref_tip)))
    conv_rows = [(n, float(np.max(np.abs(conv[n][0] - conv[finest][0]))) / peak_ref, conv[n][2])
                 for n in sorted(conv)]
    flex_ref = Reference(beam, args.modes, stiffening=False).tip(t_ref)   # simple flexure, exact
    flex_ref_fine = Reference(beam, finest, stiffening=False).tip(t_ref)
    model_gap = float(np.max(np.abs(flex_ref - ref_tip))) / peak_ref
    model_gap_rms = float(np.sqrt(np.mean((flex_ref - ref_tip) ** 2))) / peak_ref
    flex_conv = float(np.max(np.abs(flex_ref - flex_ref_fine))) / peak_ref
    log(f'  simple flexure vs stiffened: max {100 * model_gap:.3f} %, '
        f'rms {100 * model_gap_rms:.3f} % of peak')

    fd, ex, mj = configurations(args.quick)
    if args.only:
        fd, ex, mj = (confs if name in args.only else []
                      for name, confs in (('ours', fd), ('Exudyn', ex), ('MuJoCo', mj)))
    rows = []
    notes = []

    def record(sim, setup, n, dt, t, tip, wall, against, own_ref, extra=''):
        emax, erms = errors(tip, t, t_ref, own_ref, dt)
        peak_tip_mm = 1e3 * float(np.max(np.abs(tip))) if np.all(np.isfinite(tip)) else math.inf
        row = {'simulator': sim, 'setup': setup, 'elements': n, 'dt_s': dt,
               'compared_with': against, 'max_err_pct': 100 * emax, 'rms_err_pct': 100 * erms,
               'wall_s': wall, 'wall_per_sim_s': wall / END, 'real_time_factor': END / wall,
               'peak_tip_mm': peak_tip_mm, 'note': extra}
        if sim.startswith('ours'):
            smax, srms = errors(tip, t, t_ref, ref_tip, dt)
            row['max_err_vs_stiffened_pct'] = 100 * smax
            row['rms_err_vs_stiffened_pct'] = 100 * srms
        rows.append(row)
        log(f'  {sim:8s} {setup:12s} N={n:3d} dt={dt * 1e3:5.2f} ms: '
            f"max {row['max_err_pct']:8.3f} %"
            f"  rms {row['rms_err_pct']:8.3f} %  wall {wall:7.2f} s  RTF {END / wall:8.2f}")
        return tip

    samples = {}
    log('ours: simple-flexure FD vs exact simple flexure; stiffened FD vs the stiffened reference')
    for sim, setup, n, dt in fd:
        stiffened = setup.endswith('+stiffening')
        t, tip, wall = run_fd(beam, n, dt, setup.split('+')[0], stiffened)
        if stiffened:
            record(sim, setup, n, dt, t, tip, wall, 'stiffened (exact)', ref_tip)
        else:
            record(sim, setup, n, dt, t, tip, wall, 'simple flexure (exact)', flex_ref)
        samples[(sim, setup, n, dt)] = (t, tip)

    for label, runner, confs in (('Exudyn', run_exudyn, ex), ('MuJoCo', run_mujoco, mj)):
        try:
            __import__(label.lower())
        except ImportError as err:
            notes.append(f'{label} not installed ({err}); skipped. '
                         'pip install -r .ci/requirements-peers.txt')
            log(notes[-1])
            continue
        version = __import__(label.lower()).__version__
        notes.append(f'{label} {version}')
        log(f'{label} {version} vs stiffened reference')
        for sim, setup, n, dt in confs:
            try:
                if label == 'Exudyn':
                    t, tip, wall = runner(beam, n, dt)
                    extra = ''
                else:
                    t, tip, wall, extra = runner(beam, n, dt, setup)
            except Exception as err:    # a configuration that fails is a result too
                rows.append({'simulator': sim, 'setup': setup, 'elements': n, 'dt_s': dt,
                             'compared_with': 'stiffened (exact)', 'max_err_pct': math.inf,
                             'rms_err_pct': math.inf, 'wall_s': math.nan,
                             'wall_per_sim_s': math.nan, 'real_time_factor': math.nan,
                             'peak_tip_mm': math.nan,
                             'note': f'failed: {type(err).__name__}: {err}'[:200]})
                log(f'  {sim} {setup} N={n} dt={dt}: FAILED {err}')
                continue
            record(sim, setup, n, dt, t, tip, wall, 'stiffened (exact)', ref_tip, extra)
            samples[(sim, setup, n, dt)] = (t, tip)

    write_outputs(out, rows, conv_rows, model_gap, model_gap_rms, flex_conv, peak_ref, notes,
                  args.modes, finest, t_ref, ref_tip, flex_ref, samples)
    return 0


FIELDS = ['simulator', 'setup', 'elements', 'dt_s', 'compared_with', 'max_err_pct', 'rms_err_pct',
          'max_err_vs_stiffened_pct', 'rms_err_vs_stiffened_pct', 'wall_s', 'wall_per_sim_s',
          'real_time_factor', 'peak_tip_mm', 'note']


def _fmt(v, digits=3):
    if isinstance(v, float):
        if math.isnan(v):
            return ''
        if math.isinf(v):
            return 'inf'
        return f'{v:.{digits}g}'
    return str(v)


def write_outputs(out, rows, conv_rows, model_gap, model_gap_rms, flex_conv, peak_ref, notes,
                  n_modes, finest, t_ref, ref_tip, flex_ref, samples):
    with open(out / 'peers.csv', 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, '') for k in FIELDS})
    figure(out, rows)
    traces(out, t_ref, ref_tip, flex_ref, samples)
    lines = ['# Peers: the smooth maneuver in MuJoCo, Exudyn and ours', '',
             'Generated by `python -m flexbeam_sim.benchmarks.peers` '
             f"(Python {platform.python_version()}, {platform.machine()}; {'; '.join(notes)}). "
             'All numbers below come from one run of that command.', '',
             "Case: the thesis's aluminium beam (config/beam_thesis.yaml), clamped radially to a "
             'hub whose angle is prescribed: 90 degrees in te = 4.9807 s with half-cosine rate '
             'ramps of 0.05 s at both edges, observed for 8 s, gravity off, in-plane bending. '
             "Output: the tip's transverse deflection in the rotating frame.", '',
             '## Reference', '',
             'The peers are geometrically nonlinear and therefore contain centrifugal stiffening, '
             'so they are compared with the exact solution of the stiffened linear model, '
             "rho A [v_tt - thetadot^2 v + (r0+x) thetaddot] + EI v'''' - (P v')' = 0, "
             'P = rho A thetadot^2 int_x^L (r0+xi) dxi, computed here by Galerkin in '
             f'{n_modes} cantilever modes (DOP853, rtol 1e-10, split at the ramp edges). '
             f'Its peak tip deflection is {1e3 * peak_ref:.3f} mm. Convergence '
             f'(largest tip difference from {finest} modes, relative to the peak):', '',
             '| modes | max diff from finest | max abs(int Phi_m Phi_n - delta_mn) |',
             '|---|---|---|']
    for n, d, o in conv_rows:
        lines.append(f'| {n} | {d:.2e} | {o:.1e} |')
    lines += ['', 'Our FD simulates simple flexure (no stiffening) and is compared with the '
              'exact simple-flexure solution (same code, stiffening matrix off; '
              f'{n_modes} vs {finest} modes differ by {flex_conv:.1e} of the peak). '
              f'On this maneuver simple flexure is **{100 * model_gap:.3f} %** (max) / '
              f'{100 * model_gap_rms:.3f} % (RMS) of the peak away '
              'from the stiffened model: that is what leaving stiffening out costs here '
              '(the columns `*_vs_stiffened_pct` give our FD against the stiffened reference).',
              '', '## Results', '',
              'Errors: largest and RMS tip difference over 0-8 s relative to '
              "the reference's peak, on each run's own step times. "
              'Cost: wall time of the stepping (time.perf_counter) per '
              'simulated second, and the real-time factor (simulated / wall).', '',
              '| simulator | setup | elements | dt (ms) | compared with | max err % | RMS err % | '
              'wall s / sim s | real-time factor | note |',
              '|---|---|---|---|---|---|---|---|---|---|']
    for r in rows:
        cells = [r['simulator'], r['setup'], r['elements'], f"{1e3 * r['dt_s']:g}",
                 r['compared_with'], _fmt(r['max_err_pct']), _fmt(r['rms_err_pct']),
                 _fmt(r['wall_per_sim_s']), _fmt(r['real_time_factor']), r.get('note', '')]
        lines.append('| ' + ' | '.join(str(c) for c in cells) + ' |')
    lines += ['', '![error against real-time factor](peers.png)', '',
              '![tip deflection traces](peers_traces.png)', '', SETUP_NOTES]
    (out / 'peers.md').write_text('\n'.join(lines) + '\n')


SETUP_NOTES = """## Set-ups

- **Exudyn**: `ObjectANCFCable2D` elements (mass per length rho A, bending stiffness EI, axial
  stiffness EA) on `NodePoint2DSlope1` nodes; node 0 follows the hub rim (r0 cos theta, r0 sin
  theta) and its slope the hub direction (cos theta, sin theta), four `CoordinateConstraint`s with
  Python offset user functions. `SolveDynamic` (generalized-alpha, default spectral radius 0.9),
  Newton relative tolerance 1e-5: at the default 1e-8 Newton does not converge (the residual is
  dominated by the axial stiffness EA, 1e7 times EI/L^2) and the adaptive step shrinks to 1e-7 s,
  i.e. the run does not finish in minutes; 1e-5 changes the tip by ~1e-5 of its peak against 1e-6.
- **MuJoCo** (4.x: the `cable` plugin and `composite` are removed; the rod is a 1D `flexcomp` with
  `<elasticity>`, a discrete elastic rod whose vertex bending stiffness is k = E I / (l0 + l1),
  i.e. EI exactly for the in-plane I). The first edge is pinned inside the hub body
  (`<pin id="0 1"/>`, point 1 on the rim): a clamp. Hub: a hinge with armature 1e6; each step its
  angle and rate are set to the profile's and the torque that gives the next rate is applied, so
  the rod sees the prescribed motion. *careful*: circle section of radius (4I/pi)^(1/4) = 1.05 mm
  so that pi r^4/4 is the in-plane I (out-of-plane stiffness plays no part in the plane problem),
  `integrator="discrete"` (the docs' recommendation for rods; `implicit` is not supported),
  inextensible edges (`<edge equality="true"/>`, solref time constant 2 dt), lumped masses rho A l
  per point and half at the tip (flexcomp divides its `mass` equally over all points, the pinned
  ones included). *box*: the real section, `section="box" sectionsize="b/2 h/2"`, else as careful.
  *defaults*: only the physics filled in the documented way (`young` = E, flexcomp `mass` = beam
  mass) and everything else left at the documented defaults: circle section with the default radius
  0.005 m, Euler integrator, default solref.
- **ours**: `flexbeam_sim.model.methods.simulate(..., method)`, nondimensional, wall time of the
  whole call (compile included). *hermite* (the default): cubic Hermite elements stepped by 2-stage
  Gauss-Legendre, held stretches by the step's transition matrix (docs/numerics.md);
  *fd-staggered*, *fd-ghost*: the finite-difference schemes. Without a suffix: simple flexure
  against its exact solution; *+stiffening*: with the centrifugal-stiffening effect of the
  fast_spin scene, against the stiffened reference (the like-for-like comparison with the peers).
"""


def figure(out, rows):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(12, 5), sharex=True)
    styles = {('ours FD', 'fd-staggered'): ('C0', 'o'), ('ours FD', 'fd-ghost'): ('C9', 'o'),
              ('ours FD', 'fd-staggered+stiffening'): ('C3', 'D'),
              ('ours Hermite', 'hermite'): ('C6', 'P'),
              ('ours Hermite', 'hermite+stiffening'): ('k', 'P'),
              ('Exudyn', 'ANCF Cable2D'): ('C1', 's'),
              ('MuJoCo', 'careful'): ('C2', '^'), ('MuJoCo', 'box'): ('C4', 'D'),
              ('MuJoCo', 'rim-clamp'): ('C5', '<'),
              ('MuJoCo', 'defaults'): ('C3', 'v')}
    panels = ((axes[0], 'max_err_pct', 'largest tip error'),
              (axes[1], 'rms_err_pct', 'RMS tip error'))
    for ax, key, title in panels:
        for (sim, setup), (color, marker) in styles.items():
            pts = [r for r in rows if r['simulator'] == sim and r['setup'] == setup
                   and math.isfinite(r[key]) and math.isfinite(r['real_time_factor'])]
            if not pts:
                continue
            if sim.startswith('ours'):
                model = 'stiffened' if 'stiffening' in setup else 'simple flexure'
                label = f'ours {setup} ({model})'
            else:
                label = f'{sim} ({setup})'
            ax.scatter([r['real_time_factor'] for r in pts], [r[key] for r in pts], color=color,
                       marker=marker, label=label)
            for r in pts:
                ax.annotate(f"{r['elements']}/{1e3 * r['dt_s']:g}ms",
                            (r['real_time_factor'], r[key]),
                            fontsize=6, xytext=(3, 3), textcoords='offset points')
        ax.axhline(1.0, color='grey', lw=0.8, ls='--')
        ax.axvline(100.0, color='grey', lw=0.8, ls=':')
        ax.axvline(1.0, color='k', lw=0.6, ls=':')
        ax.set_xscale('log')
        ax.set_yscale('log')
        ax.set_xlabel('real-time factor (simulated s / wall s)')
        ax.set_ylabel(f'{title}, % of reference peak')
        ax.set_title(title + " vs exact solution of each simulator's model")
        ax.grid(True, which='both', alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / 'peers.png', dpi=130)
    plt.close(fig)


def traces(out, t_ref, ref_tip, flex_ref, samples):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
    axes[0].plot(t_ref, 1e3 * ref_tip, 'k', lw=1.2, label='stiffened reference')
    best = {}
    for key, (t, tip) in samples.items():
        sim, setup = key[0], key[1]
        if not np.all(np.isfinite(tip)) or np.max(np.abs(tip)) > 10 * np.max(np.abs(ref_tip)):
            continue
        # the finest configuration of each simulator/setup
        rank = key[2] / key[3]
        if (sim, setup) not in best or rank > best[(sim, setup)][0]:
            best[(sim, setup)] = (rank, key, t, tip)
    for (sim, setup), (_, key, t, tip) in best.items():
        label = f'{sim} {setup} N={key[2]} dt={1e3 * key[3]:g} ms'
        axes[0].plot(t, 1e3 * tip, lw=0.8, label=label)
        idx = np.rint(t / GRID).astype(int)
        own = flex_ref if sim.startswith('ours') and 'stiffening' not in setup else ref_tip
        axes[1].plot(t, 1e3 * (tip - own[idx]), lw=0.8, label=label)
    axes[0].set_ylabel('tip deflection (mm)')
    axes[1].set_ylabel('error vs own model (mm)')
    axes[1].set_xlabel('t (s)')
    axes[0].legend(fontsize=7)
    axes[1].legend(fontsize=7)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / 'peers_traces.png', dpi=120)
    plt.close(fig)


if __name__ == '__main__':
    sys.exit(main())
