# yaml-language-server: $schema=../docs/diagram.schema.json
diagram: fig02_hybrid_controller
description: Paper Fig. 2 - the hybrid controller. Position controller (Fig. 5, Eq. 15/16) -> tracking controller
  in two modes (Figs. 6 and 7) chosen by the fuzzy supervisor (Fig. 11) -> Plus or X mixer with quantizers
  (Figs. 8 and 9) chosen by the supervisor; the complementary filter gives the control loop its attitude; the
  EKF drift correction (Fig. 10) compensates the position controller and measures the disturbance. All
  angles in rad inside, throttle in percent.
parameters:
  Ts: 1/350                 # controller rate (s)
  Ts_sup: 1/50              # supervisor rate (s)
  airframe: "'plus'"        # the plant's geometry: 'plus' or 'x'
  hover: 38.87              # % throttle, the altitude channel's gravity offset
  drift_tau: 2.0            # s
  cf_tau: 1.0               # s, complementary filter time constant (a = 0.99715 at 350 Hz). Not Team37's
                            # a = 0.92 (33 ms): in manoeuvres a multirotor's accelerometer reads the thrust
                            # direction, not the tilt, so the accelerometer may only correct slow drift
  pos_kp: 0.32              # rad per m/s (Quad-Sim)
  pos_kd: 0.1
  angle_limit: rad(12)
  vmax: 1.0                 # m/s
  alt_kp: 8.0               # % per m: 1 % collective gives 0.385 m/s^2, so wn = 1.75 rad/s, zeta 0.55
  alt_ki: 2.0               # (Quad-Sim's 2, 1.1, 3.3 give 0.88 rad/s: a 0.8 m lag on a 0.5 m/s climb)
  alt_kd: 5.0
  dwell: 0.5                # s, supervisor minimum dwell
  fixed_mode: -1            # -1 chosen by the supervisor; 0 Extra Stable or 1 Aerobatic held
  fixed_config: -1          # -1 chosen by the supervisor; 0 Plus or 1 X held
  rules: "'supervisor.fis'" # the supervisor's rule base (a .fis file relative to fig11_supervisor.yaml)
  detector: "'ekf'"         # the supervisor's disturbance: 'ekf' the EKF's adaptive-noise reading (Fig. 10) of
                            #   the accelerometer compensated by the vel_i input; 'force_observer' the
                            #   ForceObserver on the accelerometer and the throttles sent; 'observer_ekf' the
                            #   same EKF reading of the observer's quasi-static accelerometer (gravity plus the
                            #   external force); any other name fails
  observer_mass: 1.023      # kg, the force observer's nominal mass (Quad-Sim)
  observer_tau: 0.1         # s, its filter time constant
  observer_full_scale: 2.0  # N, the observed force read as 100 % disturbance
  observer_hold: 1/50       # s, the ESCs' update period the observer models (0: throttles applied as sent)
  observer_ekf_r_max: 1.0   # m^2/s^4, the observer EKF's variance read as 100 % (as Fig. 10's)
inports:
  target: {value: [0, 0, 1.5], doc: target position (m)}
  psi_target: {doc: target yaw (rad)}
  pos: {value: [0, 0, 1.5], doc: measured position (m)}
  vel_i: {value: [0, 0, 0], doc: measured inertial velocity (m/s)}
  psi: {doc: measured yaw (rad)}
  gyro: {value: [0, 0, 0], doc: IMU rates (rad/s)}
  accel: {value: [0, 0, 9.81], doc: IMU specific force (m/s^2)}
  drift_enable: {value: 1, doc: "1 drift correction on; 0 off"}
outports: [throttle, mode, config, theta_cmd, phi_cmd, theta_c, phi_c, psi_c, theta_kf, disturbance, u_c, e_xb,
           theta_raw, drift_theta_comp, drift_phi_comp]
blocks:
  # attitude for the control loop: complementary filter on the IMU, yaw from the heading measurement
  cf: {type: ComplementaryFilterIMU, tau: cf_tau, sample_time: Ts}
  attitude: {type: Mux, inputs: 3, sample_time: Ts}
  frame: {type: ControlFrame, airframe: airframe, sample_time: Ts}
  euler_c: {type: Demux, outputs: 3, sample_time: Ts}
  rates_c: {type: Demux, outputs: 3, sample_time: Ts}
  # velocity in the control frame's heading axes (the same rotation as Eq. 15/16)
  vel_heading: {type: HeadingFrame, sample_time: Ts}
  # the EKF reads the accelerometer with the drone's own (measured) acceleration taken out
  accel_qs: {type: AccelCompensation, sample_time: Ts}
  # position controller (Fig. 5) with the drift correction (Fig. 10)
  drift: {type: fig10_drift_correction.yaml, Ts: Ts, tau: drift_tau, airframe: airframe}
  e_xy: {type: MathFunction, function: hypot, sample_time: Ts}
  position: {type: fig05_position_controller.yaml, Ts: Ts, kp: pos_kp, kd: pos_kd, limit: angle_limit, vmax: vmax}
  # the disturbance the supervisor reads: the EKF's (Fig. 10) or the force observer's on the IMU and the
  # throttles sent
  observer: {type: ForceObserver, mass: observer_mass, tau: observer_tau, full_scale: observer_full_scale,
             hold_period: observer_hold, sample_time: Ts}
  tilt: {type: Mux, inputs: 2, sample_time: Ts}
  observer_ekf: {type: AttitudeEKF, accel_noise: 0.05, r_max: observer_ekf_r_max, sample_time: Ts}
  observer_sel: {type: Constant, value: "1 if detector == 'force_observer' else 0"}
  observed: {type: Switch, threshold: 0.5, sample_time: Ts}
  detector_sel: {type: Constant,
                 value: "[0, 1, 1][0 if detector == 'ekf' else (1 if detector == 'force_observer' else (2 if detector == 'observer_ekf' else 3))]"}
  disturbance: {type: Switch, threshold: 0.5, sample_time: Ts}
  # fuzzy supervisor (Fig. 11); its choice acts from the next controller sample
  supervisor: {type: fig11_supervisor.yaml, Ts: Ts_sup, dwell: dwell, fixed_mode: fixed_mode,
               fixed_config: fixed_config, rules: rules}
  mode: {type: UnitDelay, sample_time: Ts}
  config: {type: UnitDelay, sample_time: Ts}
  # tracking controller, two modes per axis (Figs. 6 and 7); Quad-Sim gains
  pitch: {type: tracking_axis.yaml, Ts: Ts}
  roll: {type: tracking_axis.yaml, Ts: Ts}          # Jxx = Jyy: the same gains as pitch
  yaw: {type: tracking_axis.yaml, Ts: Ts, aero_kp: 4.0, aero_ki: 0.5, aero_kd: 3.5,
        stable_kp: 5.0, stable_ki: 1.0, stable_kd: 5.0, stable_kd2: 0.3}
  target_z: {type: Selector, indices: 2, sample_time: Ts}
  pos_z: {type: Selector, indices: 2, sample_time: Ts}
  altitude: {type: PID, kp: alt_kp, ki: alt_ki, kd: alt_kd, derivative_on: rate, offset: hover,
             limits: [0, 100], anti_windup: clamping, integral_limits: [-10, 10], sample_time: Ts}
  # mixers (Figs. 8 and 9), the configuration chosen by the supervisor
  plus_mixer: {type: fig08_plus_mixer.yaml, Ts: Ts}
  x_mixer: {type: fig09_x_mixer.yaml, Ts: Ts}
  mixer: {type: Switch, threshold: 0.5, sample_time: Ts}
connections:
  - in.gyro -> cf.gyro, drift.gyro, frame.rates
  - in.accel -> cf.accel, accel_qs.accel, observer.accel
  - accel_qs.accel_quasi_static -> drift.accel
  - cf.roll -> attitude.in1
  - cf.pitch -> attitude.in2
  - in.psi -> attitude.in3, drift.psi
  - attitude.out -> frame.euler, accel_qs.euler
  - in.psi_target -> frame.psi_ref
  - config.out -> frame.config, drift.config, mixer.ctrl, out.config
  - frame.euler_c -> euler_c.in
  - frame.rates_c -> rates_c.in
  - in.vel_i -> vel_heading.vec, accel_qs.vel_i
  - euler_c.out3 -> vel_heading.psi, position.psi, yaw.meas, out.psi_c
  - in.drift_enable -> drift.enable
  - in.target -> position.target, target_z.in
  - in.pos -> position.pos, pos_z.in
  - vel_heading.x -> position.u, out.u_c
  - vel_heading.y -> position.v
  - drift.theta_comp -> position.offset_theta, out.drift_theta_comp
  - drift.phi_comp -> position.offset_phi, out.drift_phi_comp
  - drift.disturbance -> disturbance.in3
  - observer.disturbance -> observed.in1
  - observer_ekf.disturbance -> observed.in3
  - observer_sel.out -> observed.ctrl
  - observed.out -> disturbance.in1
  - cf.roll -> tilt.in1
  - cf.pitch -> tilt.in2
  - tilt.out -> observer.tilt
  - observer.accel_quasi_static -> observer_ekf.accel
  - in.gyro -> observer_ekf.gyro
  - detector_sel.out -> disturbance.ctrl
  - disturbance.out -> supervisor.disturbance, out.disturbance
  - position.theta_raw -> supervisor.pitch_cmd, out.theta_raw
  - position.phi_raw -> supervisor.roll_cmd
  - frame.alpha -> supervisor.frame_angle
  - position.e_xb -> out.e_xb, e_xy.in1
  - position.e_yb -> e_xy.in2
  - e_xy.out -> drift.e_xy
  - supervisor.mode -> mode.in
  - supervisor.config -> config.in
  - mode.out -> pitch.mode, roll.mode, yaw.mode, out.mode
  - position.theta_cmd -> pitch.ref, out.theta_cmd
  - position.phi_cmd -> roll.ref, out.phi_cmd
  - euler_c.out2 -> pitch.meas, out.theta_c
  - euler_c.out1 -> roll.meas, out.phi_c
  - rates_c.out2 -> pitch.rate
  - rates_c.out1 -> roll.rate
  - frame.psi_ref_c -> yaw.ref
  - rates_c.out3 -> yaw.rate
  - pitch.angle_kf -> out.theta_kf
  - target_z.out -> altitude.ref
  - pos_z.out -> altitude.meas
  - vel_heading.z -> altitude.rate
  - altitude.out -> plus_mixer.z, x_mixer.z
  - roll.u -> plus_mixer.phi, x_mixer.phi
  - pitch.u -> plus_mixer.theta, x_mixer.theta
  - yaw.u -> plus_mixer.psi, x_mixer.psi
  - x_mixer.throttle -> mixer.in1
  - plus_mixer.throttle -> mixer.in3
  - mixer.out -> out.throttle, observer.throttle
