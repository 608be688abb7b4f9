# ROS 2 parameters of the controller nodes, with the thesis' values (Table 4.2, section 4.3.2).
# Use with: ros2 run tethered_net_sim pd_tension_controller --ros-args --params-file config/controllers.params.yaml
# Values given here override the scenario's; `ros2 param set` changes them at run time.
pd_tension_controller:
  ros__parameters:
    scenario: pd
    t_ref_n: 20.0               # [N] reference tension T_ref
    kp_rad_s_per_n: -2.0        # [rad/(s N)] K_p
    kd_rad_per_n: 0.02          # [rad/N] K_d
    pd_start_s: 34.0            # [s] PD from here on (lead-in profile before)
    max_spool_out_m_s: 5.0      # [m/s]
    max_spool_in_m_s: 2.0       # [m/s]
gain_scheduled_controller:
  ros__parameters:
    scenario: gain_scheduled_station_keeping
    t_ref_n: 20.0               # gains before the first scheduled stage fires
    kp_rad_s_per_n: -2.0
    kd_rad_per_n: 0.02
station_keeping_controller:
  ros__parameters:
    scenario: gain_scheduled_station_keeping
    trigger_drop_m: 0.25        # [m] hold once the chaser dropped this much
    release_s: -1.0             # [s] let go at this sim time; -1: never
open_loop_controller:
  ros__parameters:
    scenario: open_loop
    max_spool_out_m_s: 5.0
    max_spool_in_m_s: 2.0
