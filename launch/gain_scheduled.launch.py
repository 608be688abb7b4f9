"""`ros2 launch tethered_net_sim gain_scheduled.launch.py`: the gain_scheduled capture scenario's node graph."""
from tethered_net_sim.launch_graph import scenario_launch_description


def generate_launch_description():
    return scenario_launch_description("gain_scheduled")
