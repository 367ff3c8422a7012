"""dem: granular dynamics with the soft- and hard-sphere discrete element methods.

The same engine as `dem-cli` (the Rust crate dem-core), from Python::

    import dem
    sim = dem.Simulation.from_toml("scenes/settle.toml")
    sim.run(until=0.01)
    print(sim.energy(), sim.positions.shape)

or built piece by piece::

    sim = dem.Simulation(gravity=[0, 0, -9.81], duration=0.5)
    sim.add_material("glass", density=2500.0, stiffness=2000.0, restitution=0.5, friction=0.5)
    sim.add_particles(positions, radii=0.5e-3, material="glass")
    sim.add_wall("plane")
    sim.run()

A scene built in Python is assembled as the TOML a scene file would hold (`sim.scene_toml`) and
goes through the same validation and the same stepping code.
"""
from ._dem import SceneError, Simulation, SimulationError, __version__
from ._load import Trajectory, load
from ._plot import plot

__all__ = ["Simulation", "SceneError", "SimulationError", "Trajectory", "load", "plot", "__version__"]
