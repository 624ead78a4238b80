# flutter_ros sim node parameters (a standard ROS 2 parameter file).
# Model sections: the paper's Table 1 (non-dimensional: lengths in L, time in 1/omega0, angles in rad).
# Use with: ros2 run flutter_ros sim --ros-args --params-file msg_config/sim.yaml
flutter_sim:
  ros__parameters:
    body:
      radius_law: paper_ogive  # [-] body radius law: paper_ogive (Table 1), cylinder (R = tau/2), cone (R = tau/2 * x)
      tau: 0.1  # [L] thickness parameter tau of the radius law (max radius tau/2)
      pitch_axis: 0.5  # [L] x_alpha, centre of the rigid pitching mode
    wing:
      x_leading: 0.75  # [L] x0, wing root leading edge station
      x_trailing: 0.95  # [L] xf, wing trailing edge station (maximum span)
      sweep_deg: 30.0  # [deg] leading-edge sweep angle
      sweep_reference: body_axis  # [-] what the sweep is measured from: body_axis (leading edge at sweep_deg to the body axis: ds/dx = tan(sweep)) or span_normal (classical sweep from the spanwise normal: ds/dx = cot(sweep))
      hinge_fraction: 0.75  # [-] hinge position as a fraction of the root chord: x_beta = x0 + f (xf - x0) (Table 1: 3/4)
    structure:
      omega_h_ratio: 1.0  # [-] omega_h/omega0, plunge support (used only with modes.plunge)
      omega_alpha_ratio: 1.0  # [-] omega_alpha/omega0, pitch support
      omega_beta_ratio: 2.0  # [-] omega_beta/omega0, fin root (actuator) spring
      mu: 1.0  # [-] mass parameter mu = m0/(pi rho L^2)
      stiffness_convention: stiffness_parameter  # [-] how the frequency ratios set K: stiffness_parameter (K^ = diag((omega_i/omega0)^2) in m0 L^3 omega0^2; default, see docs/model.md) or inertia_times_frequency (K_ii = J_ii omega_i^2)
      plunge: false  # [-] include the rigid plunge mode psi = 1 (not in the paper's results)
    mass:
      model: flutter_speed  # [-] mass model: flutter_speed (S_beta identified from mass.flutter_speed), in_vacuo_frequencies (S_beta = mass.fin_static_unbalance) or explicit (mass.j_*)
      flutter_speed: 115.0  # [-] mass.model = flutter_speed: the linear flutter speed U/(omega0 L) that identifies S_beta (paper Fig. 4 and 11: 115; or one measured on a real fin)
      pitch_frequency: 0.42  # [cycles per unit omega0 t] in-vacuo pitch natural frequency f_alpha (paper: 0.42)
      fin_frequency: 13.25  # [cycles per unit omega0 t] in-vacuo fin natural frequency (paper Fig. 5: 13.25)
      fin_static_unbalance: 0.0  # [m0 L^2] mass.model = in_vacuo_frequencies (and the plunge coupling of explicit): fin static moment about the hinge S_beta = int m_w (x - x_beta) dx, + when the fin cg is aft of the hinge (0: mass-balanced)
      j_alpha: 0.1436  # [m0 L^3] explicit J_alpha_alpha
      j_alpha_beta: 0.000579  # [m0 L^3] explicit J_alpha_beta
      j_beta: 0.000579  # [m0 L^3] explicit J_beta_beta
      j_plunge: 1.0  # [m0 L] plunge generalized mass (total mass)
      plunge_alpha_coupling: 0.0  # [m0 L^2] int m (x - x_alpha) dx over body and wing (static moment about the pitch axis)
    freeplay:
      dof: beta  # [-] degree of freedom carrying the nonlinearity
      half_width: 0.0017453292519943296  # [rad] dead-band half width delta (Table 1: 0.1 deg)
      offset: 0.0  # [rad] actuator offset: centre of the band
      inner_stiffness_ratio: 0.0  # [-] stiffness inside the band / support stiffness
      outer_stiffness_ratio: 1.0  # [-] stiffness outside the band / support stiffness
      preload: 0.0  # [m0 L^3 omega0^2] moment step at the band edge (contact preload)
      enabled: true  # [-] false: the linear system (no band, support stiffness everywhere)
    initial:
      alpha: 0.0  # [rad] alpha(0)
      alpha_dot: 0.0  # [rad per unit omega0 t] d alpha/d(omega0 t) at 0
      beta: 0.0017453292519943296  # [rad] beta(0)
      beta_dot: 0.0  # [rad per unit omega0 t] d beta/d(omega0 t) at 0
      plunge: 0.0  # [L] h(0)/L (modes.plunge only)
      plunge_dot: 0.0  # [L per unit omega0 t] dh/d(omega0 t)/L at 0
    aero:
      quadrature_order: 64  # [-] Gauss-Legendre points per smooth stretch of the geometry
    reference:
      length: 1.0  # [m] reference length L (body length)
      omega0: 10.0  # [rad/s] reference frequency omega0 (in-vacuo pitch scale)
      air_density: 1.225  # [kg/m^3] air density rho at flight level
    # ---- node sections (flutter_ros.ros; docs/node.md). SI units, radians. ----
    topics:
      joint_states: /fin/joint_states  # sensor_msgs/JointState: joints alpha, beta (rad, rad/s, N m)
      hinge_moment: /fin/hinge_moment  # geometry_msgs/WrenchStamped: torque.y = structural hinge moment [N m]
      flight_condition: /fin/flight_condition  # geometry_msgs/Vector3Stamped: x = U [m/s], y = U/(omega0 L), z = offset [rad]
      actuator_states: /fin/actuator/joint_states  # sensor_msgs/JointState: joint fin_actuator, position [rad] = band centre, velocity [rad/s], effort = hinge moment [N m]
      speed_cmd: /fin/speed_cmd  # std_msgs/Float64 (subscribed): flight speed [m/s]
      offset_cmd: /fin/offset_cmd  # std_msgs/Float64 (subscribed): actuator offset = centre of the band [rad]
      commands: /fin_controller/commands  # std_msgs/Float64MultiArray (subscribed): ros2_control, data = [offset rad]
      joint_commands: /fin/joint_commands  # sensor_msgs/JointState (subscribed): ros2_control joint_state_topic_hardware_interface, position of joint beta = offset [rad]
      disturbance: ~/disturbance  # std_msgs/Float64MultiArray (subscribed): [delta alpha_dot, delta beta_dot] rad/s, now
      markers: /fin/markers  # visualization_msgs/MarkerArray: the body and the fin in frame world, rotated by alpha and beta
    qos:
      state:
        reliability: best_effort  # best_effort (sensor data) or reliable; state, hinge moment, flight condition, actuator state
        depth: 10  # keep-last depth
      commands:
        reliability: reliable  # what the command subscriptions request
        depth: 10
    time:
      mode: real_time  # real_time | sim_time (publishes /clock) | lockstep (one period per offset command or ~/step)
      physics_rate: 1000.0  # [Hz] physics ticks (real_time); sim_time steps 1/physics_rate of sim time
      publish_rate: 500.0  # [Hz] state publish rate (every round(physics_rate/publish_rate)-th tick); > 2x the highest mode
      real_time_factor: 1.0  # sim_time: sim seconds per wall second; 0 = as fast as possible
      lockstep_period: 0.01  # [s] lockstep: sim time per offset command or ~/step call
      lockstep_wait_matching_subscriptions: 0  # lockstep: the t = 0 state goes out once the state topic has this many subscriptions
      realtime_priority: 0  # [-] SCHED_FIFO priority (1-99) of the physics thread; 0 = the host's default scheduling (refused without CAP_SYS_NICE: logged, the run goes on)
      overrun_tolerance: 0.5  # [periods] a tick later than (1 + this) periods is an overrun
    actuator:
      preset: ideal  # ideal (the paper's: band centre = command) | electromechanical (150 rad/s, zeta 0.7, 300 deg/s, +-20 deg)
    diagnostics:
      period: 1.0  # [s] /diagnostics period
    flight:
      speed: 250.0  # [m/s] flight speed U at start-up (V = U/(omega0 L) = 25: the paper's Fig. 8, an LCO1 limit cycle at 1.30 cycles per unit omega0 t = 13 Hz)
    limits:
      max_speed: 3000.0  # [m/s] speed commands above this are refused
      max_offset: 0.1  # [rad] |offset| commands above this are refused
      max_disturbance: 10.0  # [rad/s] disturbances with a |rate jump| above this are refused
      divergence_bound: 0.35  # [rad] |alpha| or |beta| past this: diverged, state held, diagnostics ERROR
    display:
      rate: 30.0  # [Hz] the markers and the Foxglove time broadcast
      markers: true  # publish the body and the fin on topics.markers (RViz, Foxglove's 3D panel)
      angle_scale: 1.0  # the markers draw alpha and beta this many times larger (the band is +-0.1 deg; 50 shows it)
      robot_description: true  # publish the URDF on /robot_description (transient local), as controller_manager reads it
    foxglove:
      enabled: false  # serve the Foxglove WebSocket protocol (ws://address:port, subprotocol foxglove.sdk.v1)
      port: 8765  # 0: any free port (logged)
      address: 127.0.0.1  # this machine only; 0.0.0.0 opens it (and the commands) to the network
    record:
      enabled: true  # record all published and received topics to bags/<run_name>/ (MCAP)
      folder: bags  # bag folder (relative to the working directory)
      run_name: ""  # empty: sim_<UTC date>_<time>
      compression: zstd  # zstd | lz4 | none
      queue_size: 10000  # [messages] recorder lag before it drops (counted in /diagnostics)
