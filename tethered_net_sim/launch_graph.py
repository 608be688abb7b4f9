"""The launch description of a scenario's graph, for `ros2 launch` on a ROS 2 install.

The files under ``launch/`` call this with their scenario's name; the nodes are those
`graph.graph_nodes` names (the same list `tnet graph` starts as processes). Launch
arguments: ``scenario`` (a name or a YAML path; default the file's scenario),
``lockstep``, ``real_time_factor``, ``output_dir``.
"""

from __future__ import annotations

from .graph import graph_nodes
from .scenario import load_scenario

EXECUTABLES = {
    "tethered_net_sim.physics_node": "physics_node",
    "controllers.nodes.open_loop_node": "open_loop_controller",
    "controllers.nodes.pd_tension_node": "pd_tension_controller",
    "controllers.nodes.gain_scheduled_node": "gain_scheduled_controller",
    "controllers.nodes.station_keeping_node": "station_keeping_controller",
}


def scenario_launch_description(default_scenario: str):
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    scenario = LaunchConfiguration("scenario")
    actions = [
        DeclareLaunchArgument("scenario", default_value=default_scenario,
                              description="capture scenario: name or YAML path"),
        DeclareLaunchArgument("lockstep", default_value="true"),
        DeclareLaunchArgument("real_time_factor", default_value="0.0"),
        DeclareLaunchArgument("output_dir", default_value=""),
    ]
    common = {"scenario": scenario, "use_sim_time": True}
    for label, module in graph_nodes(load_scenario(default_scenario)):
        params = dict(common)
        if label == "physics":
            params.update(lockstep=LaunchConfiguration("lockstep"),
                          real_time_factor=LaunchConfiguration("real_time_factor"),
                          output_dir=LaunchConfiguration("output_dir"))
        actions.append(Node(package="tethered_net_sim", executable=EXECUTABLES[module],
                            output="screen", parameters=[params]))
    return LaunchDescription(actions)
