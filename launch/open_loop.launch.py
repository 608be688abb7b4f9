"""`ros2 launch tethered_net_sim open_loop.launch.py`: the open_loop capture scenario's node graph."""
from tethered_net_sim.launch_graph import scenario_launch_description


def generate_launch_description():
    return scenario_launch_description("open_loop")
