"""`ros2 launch tethered_net_sim gain_scheduled_station_keeping.launch.py`: the gain_scheduled_station_keeping capture scenario's node graph."""
from tethered_net_sim.launch_graph import scenario_launch_description


def generate_launch_description():
    return scenario_launch_description("gain_scheduled_station_keeping")
