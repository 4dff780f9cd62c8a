# yaml-language-server: $schema=../../docs/diagram.schema.json
diagram: indoor_vehicle
description: The paper's hybrid controller (Fig. 2) closed around the quadcopter in a room - the vehicle of the
  indoor missions. Controller and IMU 350 Hz, ESC 50 Hz, room and air 100 Hz, plant RK4 at 1/1050 s. The room
  (floor, ceiling, walls and obstacles as boxes) acts on each rotor (blocks/vehicle/proximity.py), a jet (fan,
  air-conditioning outlet or doorway draught) blows through it (JetGust), and the disturbance level selects
  every coefficient from the published ranges (docs/indoor-aerodynamics.md). A rotor or the body striking the
  floor (faster than a landing), the ceiling or a wall is a located event that ends the flight as a crash
  (QuadcopterInRoom, blocks/vehicle/collision.py). The supervisor's disturbance comes from the EKF on the
  accelerometer compensated with the plant's true velocity (detector 'true_state_ekf'), from a force observer
  on the IMU and the throttles sent (detector 'force_observer', blocks/vehicle/observer.py) or from the same EKF
  reading of that observer's quasi-static accelerometer (detector 'observer_ekf').
parameters:
  Ts: 1/350                 # controller and IMU rate (s)
  Ts_esc: 1/50              # motor command (ESC) rate (s)
  Ts_env: 1/100             # room and air update rate (s): their spectra lie below ~10 Hz
  seed: 1                   # every random source derives from this
  drift: 1                  # 1 drift correction on, 0 off
  fixed_mode: -1            # -1 the supervisor chooses; 0 Extra Stable or 1 Aerobatic held
  fixed_config: -1          # -1 the supervisor chooses; 0 Plus or 1 X held
  start: [0, 0, 0]          # m, initial position
  floor: 0.0                # m
  ceiling: inf              # m (inf: none)
  boxes: []                 # m, walls and obstacles: rows [xmin, ymin, zmin, xmax, ymax, zmax]
  jet_origin: [0, 0, 1]     # m, outlet centre of the jet
  jet_axis: [1, 0, 0]       # its direction
  jet_diameter: 0.3         # m, outlet diameter (equivalent sqrt(4 A / pi) for a door)
  jet_scale: 0              # 1: the room has a jet; 0: none
  crash: 1                  # 1: a contact ends the flight (the plant held from the crash on); 0: contacts are
                            #   located and reported only and the flight goes on (through the surface)
  detector: "'true_state_ekf'"  # the supervisor's disturbance: 'true_state_ekf' the EKF's adaptive-noise
                            #   reading of the accelerometer compensated with the plant's TRUE velocity (it cancels
                            #   every external force); 'force_observer' ForceObserver on the IMU's specific
                            #   force and the throttles sent to the ESCs (no true state); 'observer_ekf' the EKF's
                            #   reading of the observer's quasi-static accelerometer (no true state)
  rules: "'supervisor.fis'" # the supervisor's rule base (relative to diagrams/fig11_supervisor.yaml): the paper's,
                            #   or studies/supervisor_decoupled.fis, studies/supervisor_plus_near.fis
  plus_moment_gain: 1       # roll/pitch moment per percent of correction while Plus flies, times this: sqrt(2)
                            #   gives Plus the X mixer's (section 5: X's 4 motors carry each axis at lever
                            #   d sin 45, sqrt(2) times Plus's 2 at d), so Plus and X fly at equal loop gain
  x_moment_gain: 1          # the same for X (1/sqrt(2): X at Plus's loop gain)
  observer_tau: 0.1         # s, the force observer's filter time constant
  observer_full_scale: 2.0  # N, the observed force read as 100 % disturbance (20 % threshold: 0.4 N)
  # ---- the disturbance level: 0 calm (no proximity effect, still air), 1 low, 2 middle, 3 high end of the
  # published ranges, 4 the high end plus a synthetic test disturbance near surfaces (not physics: white force
  # noise drawn every 350 Hz sample, the only kind the supervisor's detector can see; reference model 7a).
  # Sources, fits and ranges: docs/indoor-aerodynamics.md, sections 1-5.
  level: 2
  ground_ca: "[0, 0.466, 0.526, 0.526, 0.526][level]"   # floor, 1 + c_a exp(-c_b h/R): Du Mutel et al. 2024,
  ground_cb: "[1, 2.083, 2.083, 1.741, 1.741][level]"   #   12 in and 10 in fits (section 1)
  ceiling_ca: "[0, 0.218, 0.19, 0.167, 0.167][level]"   # ceiling, same form: Du Mutel et al. 2024, 12 in (short
  ceiling_cb: "[1, 1.288, 0.87, 0.452, 0.452][level]"   #   reach) to 10 in (long reach) (section 2)
  wall_k_level: "[0, 0, 0.02, 0.05, 0.05][level]"       # wall pull at contact, fraction of thrust: no published
                                                      #   magnitude; 0 to 0.05 (section 3)
  turb_max_level: "[0, 0.01, 0.03, 0.10, 0.10][level]"  # recirculation, rms thrust fraction at a surface: no
                                                      #   published measurement; 0.01 to 0.10 (section 4)
  wall_k: -1                # -1: the level's wall pull; a value >= 0 sets it (swept from 0, any level)
  turb_max: -1              # -1: the level's recirculation; a value >= 0 sets it (swept from 0, any level)
  jet_u0: "[0, 0.5, 1.5, 3.4, 3.4][level]"              # m/s, outlet speed: Olejnik et al. 2022's indoor fan
                                                      #   range 0.5-3.4 m/s (section 5)
  jet_intensity: "[0, 0.1, 0.2, 0.25, 0.25][level]"     # jet turbulence over its local speed (section 5)
  probe_sigma: "[0, 0, 0, 0, 0.5][level]"               # N per axis, the synthetic test disturbance at a surface
  plant_mass: 1.023         # kg (reference model section 4)
  f_test: [0, 0, 0]         # N, inertial: a constant force added on the plant (for tests of the detectors)
inports:
  target: {value: [0, 0, 1.5], doc: target position (m)}
  psi_target: {doc: target yaw (rad)}
outports: [position, vel_i, euler, mode, config, disturbance, clearance, contact, throttle, thrust_ratio,
           air_speed, crashed, crash_time, impact_speed, f_dist]
blocks:
  ctrl: {type: ../fig02_hybrid_controller.yaml, Ts: Ts, fixed_mode: fixed_mode, fixed_config: fixed_config,
         detector: "'ekf' if detector == 'true_state_ekf' else detector",
         observer_mass: plant_mass, observer_tau: observer_tau, observer_full_scale: observer_full_scale,
         observer_hold: Ts_esc, rules: rules}
  drift_on: {type: Constant, value: drift}
  # the moment gain of the configuration flying: each opposite pair's differential throttle (motors 1-3 and
  # 2-4, the airframe's two moment axes) times the gain, the pair's mean (collective and yaw) kept
  opposite: {type: Selector, indices: [2, 3, 0, 1], sample_time: Ts}   # motor 3, 4, 1, 2: each one's opposite
  plus_own: {type: Gain, gain: (1 + plus_moment_gain) / 2, sample_time: Ts}
  plus_opp: {type: Gain, gain: (1 - plus_moment_gain) / 2, sample_time: Ts}
  plus_moment: {type: Sum, signs: "++", sample_time: Ts}
  x_own: {type: Gain, gain: (1 + x_moment_gain) / 2, sample_time: Ts}
  x_opp: {type: Gain, gain: (1 - x_moment_gain) / 2, sample_time: Ts}
  x_moment: {type: Sum, signs: "++", sample_time: Ts}
  moment: {type: Switch, threshold: 0.5, sample_time: Ts}
  throttle_limit: {type: Saturation, lower: 0, upper: 100, sample_time: Ts}
  esc: {type: ZeroOrderHold, sample_time: Ts_esc}
  motors: {type: Motor}
  plant: {type: QuadcopterInRoom, geometry: plus, mass: plant_mass, ground: true, position: start, ceiling: ceiling,
          boxes: boxes, crash: crash}
  yaw: {type: Selector, indices: 2, sample_time: Ts}
  imu: {type: IMU, seed: seed, sample_time: Ts}
  room: {type: Room, floor: floor, ceiling: ceiling, boxes: boxes, ground_ca: ground_ca, ground_cb: ground_cb,
         ceiling_ca: ceiling_ca, ceiling_cb: ceiling_cb, wall_k: "wall_k_level if wall_k < 0 else wall_k",
         turb_max: "turb_max_level if turb_max < 0 else turb_max",
         initial_position: start, seed: seed + 2, sample_time: Ts_env}
  jet: {type: JetGust, origin: jet_origin, axis: jet_axis, diameter: jet_diameter, u0: jet_scale * jet_u0,
        intensity: jet_intensity, initial_position: start, seed: seed + 3, sample_time: Ts_env}
  air: {type: Wind, seed: seed + 1, sample_time: Ts_env}
  probe: {type: RandomNumber, mean: [0, 0, 0], variance: [probe_sigma**2, probe_sigma**2, probe_sigma**2],
          seed: seed + 4, sample_time: Ts}
  probe_near: {type: Product, ops: "**", sample_time: Ts}
  test_force: {type: Constant, value: f_test}
  forces: {type: Sum, signs: "++++"}
connections:
  - in.target -> ctrl.target
  - in.psi_target -> ctrl.psi_target
  - plant.position -> ctrl.pos, room.position, jet.position, out.position
  - plant.vel_i -> ctrl.vel_i, air.v_drone, out.vel_i
  - plant.euler -> yaw.in, room.euler, out.euler
  - yaw.out -> ctrl.psi
  - imu.gyro -> ctrl.gyro
  - imu.accel -> ctrl.accel
  - drift_on.out -> ctrl.drift_enable
  - ctrl.throttle -> opposite.in, plus_own.in, x_own.in
  - opposite.out -> plus_opp.in, x_opp.in
  - plus_own.out -> plus_moment.in1
  - plus_opp.out -> plus_moment.in2
  - x_own.out -> x_moment.in1
  - x_opp.out -> x_moment.in2
  - x_moment.out -> moment.in1
  - plus_moment.out -> moment.in3
  - moment.out -> throttle_limit.in
  - throttle_limit.out -> esc.in, out.throttle
  - esc.out -> motors.throttle
  - motors.omega -> plant.omega, room.omega
  - jet.v_jet -> air.v_extra
  - air.force -> forces.in1
  - room.force -> forces.in2
  - probe.out -> probe_near.in1
  - room.near -> probe_near.in2
  - probe_near.out -> forces.in3
  - test_force.out -> forces.in4
  - forces.out -> plant.f_dist, out.f_dist
  - room.moment -> plant.m_dist
  - plant.rates -> imu.rates
  - plant.specific_force -> imu.specific_force
  - ctrl.mode -> out.mode
  - ctrl.config -> moment.ctrl, out.config
  - ctrl.disturbance -> out.disturbance
  - room.clearance -> out.clearance
  - room.contact -> out.contact
  - room.thrust_ratio -> out.thrust_ratio
  - jet.speed -> out.air_speed
  - plant.crashed -> out.crashed
  - plant.crash_time -> out.crash_time
  - plant.impact_speed -> out.impact_speed
