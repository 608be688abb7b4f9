# Double-tether configuration: the perimeter rings are split in two halves,
# each half gathered on its own tether to the chaser's winch.
#
# Every key below is written out with its default; any of them may be left out.
# Units are in the key names. Physical parameters are the thesis' Table 3.1,
# initial conditions its Table 3.2; the simulation and metrics sections are
# simulator settings, not thesis values.
#
# The thesis gives no damping ratio for the net threads or the tether:
# damping_ratio 0.1 is an assumption.

name: double                    # free text label for outputs (defaults to the file stem)
configuration: double           # none | center | single | double: how the net is tethered

net:                            # square net of threads (Table 3.1)
  side_length_m: 22.0           # [m] side L of the square net
  mesh_length_m: 1.0            # [m] mesh size; side/mesh must be an integer, N = side/mesh + 1 nodes per side
  thread_radius_m: 0.0005       # [m] radius of a net thread
  youngs_modulus_pa: 70.0e+9    # [Pa] Young's modulus of the thread material
  density_kg_m3: 1390.0         # [kg/m^3] density of the thread material
  damping_ratio: 0.1            # [-] thread damping ratio (assumption, not in the thesis)

corner_masses:                  # the four bullets that pull the net open (Table 3.1)
  mass_kg: 0.75                 # [kg] mass of each corner mass
  thread_length_m: 1.414        # [m] length of the thread joining it to the net corner
  thread_radius_m: 0.0007       # [m] radius of that thread

tether:                         # tether(s) from winch to net (Table 3.1)
  radius_m: 0.002               # [m] tether radius r_t
  youngs_modulus_pa: 70.0e+9    # [Pa] Young's modulus of the tether
  density_kg_m3: 1390.0         # [kg/m^3] density of the tether
  damping_ratio: 0.1            # [-] tether damping ratio (assumption, not in the thesis)
  section_length_m: 0.1         # [m] length of one tether section: Table 3.1's l_sec
  perimeter_ring_count: 16      # [-] rings on the net perimeter; even, double gives each tether half
  initial_layout: folded        # folded: the deployed route's length stowed with the net (slack);
                                # threaded: laid unstretched through the stowed rings (README)
                                # partial: partial_fold_fraction of the extra length stowed
  partial_fold_fraction: 0.5    # [-] 0..1, used by the partial layout only (0 = threaded, 1 = folded)

chaser:                         # chaser spacecraft, a cube (Table 3.1)
  side_length_m: 1.5            # [m] side of the cube
  mass_kg: 1600.0               # [kg] chaser mass

winch:                          # winch drum on the chaser (Table 3.1)
  mass_kg: 0.1                  # [kg] drum mass m_w (inertia 0.5 m_w r_w^2)
  radius_m: 0.05                # [m] drum radius r_w (lever arm r_w + r_t)
  length_m: 0.14                # [m] drum length
  mode: free                    # free | locked | velocity: how the drum is driven
  commanded_rate_rad_s: 0.0     # [rad/s] drum rate in velocity mode; positive reels in
  max_torque_n_m: 50.0          # [N m] drive torque limit
  max_rate_rad_s: 200.0         # [rad/s] drum rate limit
  free_damping_n_m_s: 0.0       # [N m s/rad] bearing drag of the free drum (thesis: none; a
                                # sensitivity parameter)
  payout_velocity: chaser       # chaser: a paid-out section starts at the chaser's velocity (paying out never adds energy);
                                # tether: it leaves with the tether's speed, as off a drum whose coil had mass (README)
  ring_stop_m: 0.1              # [m] tether left between the drum and a net ring reeled up to it: the ring jams at the
                                # fairlead and the drum reels in no further (docs/model.md: the ring stop)

initial_conditions:             # launch state (Table 3.2)
  corner_mass_speed_m_s: 2.5    # [m/s] shooting speed of the corner masses
  shooting_angle_deg: 40.0      # [deg] shooting angle of the corner masses, 0 <= x < 90
  net_speed_m_s: 0.0            # [m/s] initial speed of the stowed net
  stowing_ratio: 0.1            # [-] stowed net size / deployed size, 0 < x <= 1
  chaser_distance_m: 2.0        # [m] distance from the chaser to the stowed net

simulation:                     # integrator (simulator setting)
  time_step_s: 0.001            # [s] outer time step
  duration_s: 20.0              # [s] simulated time
  substeps: 1                   # [-] XPBD substeps per time step (docs/deployment.md: substep sensitivity)
  substep_rule: fixed           # fixed | tension: every step at `substeps`, or the fewest substeps (up to `substeps`) that
                                # keep the last step's peak tether tension within substep_tension_fraction of the limit (docs/model.md)
  substep_tension_fraction: 0.5 # [-] of the stability limit T*(n) (tension rule only)
  iterations: 1                 # [-] solver iterations per substep
  iterations_before_contact: 1  # [-] the same until the net first touches a target (none here: the whole run)
  substeps_before_contact: 1    # [-] the least substeps a step takes until then (1: no floor; docs/capture.md, the opening in the substeps)
  tension_active_set: remove_and_add  # remove_and_add | remove_only: the re-activating tension-only solve, or the one that only drops groups (README)
  tension_add_rounds: 8         # [-] passes that may take slack groups back in; 2 left snaps half-solved (docs/deployment.md: ensembles)
  tether_geometric_stiffness: explicit  # explicit | implicit: how a tether correction takes the turn of the tension's direction; explicit diverges above m l / (3 h^2), implicit is experimental (README)
  output_interval_s: 0.05       # [s] sampling interval of recorded outputs, >= time_step_s

metrics:                        # deployment metrics (simulator setting)
  area_threshold: 0.8           # [-] area ratio A/L^2 counted as deployed (the threshold line of Fig. 3.2)
  plane_z_m: -22.0              # [m] z of the plane the net is measured against
  plane_distance_m: 1.0         # [m] distance from that plane that counts as reaching it
