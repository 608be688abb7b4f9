# Capture scenario, PD tension control with gain scheduling (thesis section 4.3.2, Fig 4.6):
# as pd.yaml, with the gains switched on the chaser's drop and the tether length.
#
# Every key below is written out. A key left out takes the built-in default, which for the
# tether's density and stowed layout and for the substep settings is not the value here.
# Units are in the key names. All capture scenarios use the double tether-actuated closing
# mechanism; the initial conditions are Table 4.1 (= Table 3.2), the target is the thesis'
# section 4.1.3. double.yaml explains the deployment sections.
#
# The thesis gives no damping ratio for the net threads or the tether (damping_ratio 0.1 is an
# assumption), and Vortex's contact parameters are not listed (the contact section is ours).

name: gain_scheduled            # free text label for outputs (defaults to the file stem)
configuration: double           # none | center | single | double: how the net is tethered (Chapter 4: double)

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
  radius_m: 0.002               # [m] tether radius r_t (also its contact capsule radius)
  youngs_modulus_pa: 70.0e+9    # [Pa] Young's modulus of the tether
  # [kg/m^3] density of the tether: NOT Table 3.1's 1390. The thesis' own mass ratio
  # M_CM/M_total = 0.7 (section 3.3; M_CM = 3 kg, M_net = 1.12 kg with the corner threads) leaves 0.166 kg for the
  # 88 m of perimeter tether: 1.88 g/m, i.e. 149.8 kg/m^3 at r_t = 2 mm (Table 3.1's values
  # give 17.5 g/m, and with them the net reaches the target only at 23-24 s: docs/capture.md).
  density_kg_m3: 149.8
  damping_ratio: 0.1            # [-] tether damping ratio (assumption, not in the thesis)
  section_length_m: 0.1         # [m] length of one tether section: Table 3.1's l_sec
  perimeter_ring_count: 16      # [-] rings on the net perimeter; even, double gives each tether half
  # partial (0.475): the captures' layout, NOT the deployments' folded. The thesis does not say how
  # its tether was stowed; it says the net is about 60 % open (A/L^2 0.6) when it first touches the
  # target at 16.3 s (section 4.1.3, Fig 4.3). With the opening converged (4 iterations before
  # contact), ten launches of the net without a target at f = 0.45-1 give A/L^2 0.41-0.91 at 16.3 s,
  # and 0.475 gives 0.60-0.62; twenty launches of this run arrive 0.61 open at 15.98 s (docs/capture.md)
  initial_layout: partial       # folded: the deployed route's length stowed with the net (slack);
                                # threaded: laid unstretched through the stowed rings (README)
                                # partial: partial_fold_fraction of the extra length stowed
  partial_fold_fraction: 0.475  # [-] 0..1, used by the partial layout only (0 = threaded, 1 = folded)

chaser:                         # chaser spacecraft, a cube (Table 3.1)
  side_length_m: 1.5            # [m] side of the cube
  mass_kg: 1600.0               # [kg] chaser mass

winch:                          # winch drum on the chaser (Table 3.1)
  mass_kg: 0.1                  # [kg] drum mass m_w (inertia 0.5 m_w r_w^2)
  radius_m: 0.05                # [m] drum radius r_w (lever arm r_w + r_t)
  length_m: 0.14                # [m] drum length
  mode: free                    # free | locked | velocity: how the drum is driven without a
                                # control law; the law's commands replace it
  commanded_rate_rad_s: 0.0     # [rad/s] drum rate in velocity mode; positive reels in
  max_torque_n_m: 50.0          # [N m] drive torque limit
  max_rate_rad_s: 200.0         # [rad/s] drum rate limit
  free_damping_n_m_s: 0.0       # [N m s/rad] bearing drag of the free drum (thesis: none; a
                                # sensitivity parameter)
  payout_velocity: chaser       # chaser: a paid-out section starts at the chaser's velocity (paying out never adds energy);
                                # tether: it leaves with the tether's speed, as off a drum whose coil had mass (README)
  ring_stop_m: 0.1              # [m] tether left between the drum and a net ring reeled up to it: the ring jams at the
                                # fairlead and the drum reels in no further (docs/model.md: the ring stop)

initial_conditions:             # launch state (Table 4.1 = Table 3.2)
  corner_mass_speed_m_s: 2.5    # [m/s] shooting speed of the corner masses
  shooting_angle_deg: 40.0      # [deg] shooting angle of the corner masses, 0 <= x < 90
  net_speed_m_s: 0.0            # [m/s] initial speed of the stowed net
  stowing_ratio: 0.1            # [-] stowed net size / deployed size, 0 < x <= 1
  chaser_distance_m: 2.0        # [m] distance from the chaser to the stowed net

target:                         # target debris (Table 4.1, section 4.1.3); null or absent: no target
  urdf: zenit2                  # packaged name (tethered_net_sim/targets/<name>.urdf) or a .urdf path
                                # (relative paths are from this file's directory)
  position_m: [1.1, -0.65, -23.95]      # [m] centre of mass r_G; its top is at z = -22 (d_target = 22 m)
  orientation_rpy_deg: [0.0, 0.0, 59.4208] # [deg] fixed-axis roll, pitch, yaw: main cylinder axis in the
                                        # xy-plane, crossing the net's deployment axis (section 4.1.3, Fig 4.2): the axis
                                        # through r_G runs along (-1.1, 0.65), yaw = atan2(1.1, 0.65), and the
                                        # stage body's side (the URDF's +y) faces the deployment axis
  velocity_m_s: [0.0, 0.0, 0.0]         # [m/s] initial velocity (constant distance to the chaser)
  angular_velocity_rad_s: [0.0, 0.0, 0.0]  # [rad/s] initial angular velocity (zero, section 4.1.3)

contact:                        # net/tether/corner-mass contact with the target
                                # The thesis (Vortex) lists no contact parameters:
                                # all of these are our assumptions.
  stiffness_n_m: 1000.0         # [N/m] normal contact stiffness (compliant penalty)
  damping_n_s_m: 1.0            # [N s/m] normal contact damping
  friction_coefficient: 0.3     # [-] Coulomb friction coefficient
  tether_friction_coefficient: null  # [-] the tether's own; null: friction_coefficient (tether and net
                                # are both Technora, section 3.3); a sensitivity parameter (README)
  net_node_radius_m: 0.01       # [m] contact radius of a net node
  corner_mass_radius_m: 0.0405  # [m] contact radius of a corner mass: an aluminium sphere of 0.75 kg
  capsule_test_spacing_m: 0.1   # [m] a tether section's capsule is tested at points about this far apart (the deepest
                                # takes the contact); a section up to 1.5 times as long is tested at its middle
                                # (the tether's contact capsule radius is tether.radius_m)

simulation:                     # integrator (simulator setting)
  time_step_s: 0.001            # [s] outer time step
  duration_s: 120.0             # [s] simulated time (Fig 4.6)
  substeps: 8                   # [-] XPBD substeps per time step, the most a step takes under the tension rule. The tether solve is
                                # stable up to n^2 m l / (3 dt^2): 6.3 N at 1 substep, 25 N at 2, 400 N at 8. The PD laws hold 20 N, and the
                                # snaps reach 100-590 N; with at most 2 some launches made 8-170 J from nowhere (docs/capture.md: convergence)
  substep_rule: tension         # fixed | tension: every step at `substeps`, or the fewest substeps that keep the last
                                # step's peak tether tension within substep_tension_fraction of the limit (docs/model.md)
  substep_tension_fraction: 0.7 # [-] of the stability limit T*(n); here 1 substep up to 4.4 N, 2 up to 17.6 N, 3 up to 39.5 N, 8 above 215 N
                                # (0.5 until 2026-12-18; docs/model.md: which fraction)
  iterations: 1                 # [-] solver iterations per substep
  iterations_before_contact: 4  # [-] the same until the net first touches the target: the free drum's
                                # pay-out through the rings needs 4 to converge at 1 substep (docs/capture.md)
  substeps_before_contact: 1    # [-] the least substeps a step takes until then; 1: the tension rule's count.
                                # The opening still moves with the substeps (8: 0.56 open, 8 m less paid out;
                                # docs/capture.md: the opening in the substeps)
  tension_active_set: remove_and_add  # remove_and_add | remove_only: the re-activating tension-only solve, or the one that only drops groups (README)
  tension_add_rounds: 8         # [-] passes that may take slack groups back in; 2 left snaps half-solved (docs/deployment.md: ensembles)
  tether_geometric_stiffness: explicit  # explicit | implicit: how a tether correction takes the turn of the tension's direction; explicit diverges above m l / (3 h^2), implicit is experimental (README)
  output_interval_s: 0.05       # [s] sampling interval of recorded outputs, >= time_step_s

metrics:                        # deployment and capture metrics (simulator setting)
  area_threshold: 0.8           # [-] area ratio A/L^2 counted as deployed (the threshold line of Fig. 3.2)
  plane_z_m: -22.0              # [m] z of the plane the net is measured against (the target's top)
  plane_distance_m: 1.0         # [m] distance from that plane that counts as reaching it
  slip_area_increase: 0.05      # [-] rise of A/L^2 above its running minimum, after closure started,
                                # that counts as slip-off (section 4.1.2)

control:                        # winch control law (Chapter 4); validated by controllers.config
  law: gain_scheduled           # free | open_loop | pd | gain_scheduled; only that law's section may appear
  gain_scheduled:               # PD tension control with gain switches (section 4.3.2)
    period_s: 0.1               # [s] control period
    limits:                     # practical tether speed limits (Lanzani, section 4.2.2)
      max_spool_out_m_s: 5.0    # [m/s] most paying-out speed (controlled deployment)
      max_spool_in_m_s: 2.0     # [m/s] most reeling-in speed (retrieval)
    t_ref_n: 20.0               # [N] reference tension T_ref (Table 4.2)
    kp_rad_s_per_n: -2.0        # [rad/(s N)] proportional gain K_p (Table 4.2; < 0 reels in at zero tension)
    kd_rad_per_n: 0.02          # [rad/N] derivative gain K_d (Table 4.2)
    lead_in:                    # timed profile before the PD law takes over, as open_loop's segments
      - {start_s: 0.0, mode: free, phase: free_deployment, closing: false}
      - {start_s: 15.0, mode: velocity, spool_rate_m_s: 2.5, phase: spool_out, closing: false}
      - {start_s: 18.0, mode: velocity, spool_rate_m_s: 1.0, phase: spool_out, closing: false}
      # closure lead-in: 20 rad/s (reeling in) for 10 s, until pd_start_s
      - {start_s: 24.0, mode: velocity, rate_rad_s: 20.0, phase: closure_lead_in, closing: true}
    pd_start_s: 34.0            # [s] PD tension control from here to the end of the run
    tethers_on_drum: 2          # [-] tethers sharing the winch torque: T = tau_w / (2 (r_w + r_t)) (Eq 4.3)
    schedule:                   # gain switches (section 4.3.2), in order: once a stage's condition holds
                                # (chaser_drop_m: the chaser z has dropped this much; tether_length_below_m:
                                # the longest tether is shorter) its gains apply; a gain left out is kept
      - {chaser_drop_m: 0.25, kp_rad_s_per_n: -1.0, kd_rad_per_n: 0.02}
      - {tether_length_below_m: 36.0, kp_rad_s_per_n: -0.5, kd_rad_per_n: 0.01}
      - {tether_length_below_m: 33.0, t_ref_n: 5.0}
  station_keeping: null         # null: the chaser is never held fixed (gain_scheduled_station_keeping.yaml)
