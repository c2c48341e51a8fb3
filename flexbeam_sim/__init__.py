"""
flexbeam_sim: a flexible beam on a rotating hub, as a ROS 2 node and in process.

`flexbeam_sim.Simulator` (flexbeam_sim/sim/simulator.py) is the simulator
without ROS; it is imported on first use, so importing the package stays cheap.
"""


def __getattr__(name):
    if name in ('Simulator', 'Observation', 'SettingsError', 'CommandRefused'):
        from flexbeam_sim.sim import simulator
        return getattr(simulator, name)
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
