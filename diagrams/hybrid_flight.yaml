# yaml-language-server: $schema=../docs/diagram.schema.json
diagram: hybrid_flight
description: The paper's hybrid flight (Fig. 2 closed around the vehicle) - an indoor waypoint mission (take
  off, a square at 1.5 m, one sharp manoeuvre toward a wall, return, land) through a wind gust, with
  turbulence near the wall. Controller 350 Hz, ESC 50 Hz, plant RK4 at 1/1050 s (under 1 ms).
parameters:
  Ts: 1/350                 # controller and IMU rate (s)
  Ts_esc: 1/50              # motor command (ESC) rate (s)
  Ts_env: 1/100             # wind and turbulence update rate (s): their spectra lie below ~5 Hz
  seed: 1                   # every random source derives from this
  drift: 1                  # 1 drift correction on, 0 off
  alt: 1.5                  # m, mission altitude
  side: 2.0                 # m, side of the square
  dash: 3.6                 # m, the sharp manoeuvre: a jump of the target along +x
  wall_x: 4.2               # m, a wall (plane x = wall_x) the dash runs toward
  wind_steady: [0, 0, 0]    # m/s, steady wind (inertial)
  gust_start: 16.0          # s
  gust_amplitude: [0, 2.5, 0]   # m/s, a 1-cosine gust from the right
  plant_model: "'plant_native.yaml'"   # the plant subsystem: plant_native.yaml, or plant_fmu.yaml (the FMU)
  plant_fmu: "'../results/quadcopter.fmu'"   # the exported FMU, for plant_fmu.yaml
solver: {method: rk4, step: 1/1050, stop: 62}
blocks:
  mission:
    type: Waypoints
    points: [[0, 0, 0], [0, 0, alt], [side, 0, alt], [side, side, alt], [0, side, alt], [0, 0, alt],
             [dash, 0, alt], [0, 0, alt], [0, 0, 0]]
    speed: [0.5, 0.5, 0.5, 0.5, 0.5, 0, 0, 0.4]
    hold: [1, 5, 3, 3, 3, 4, 8, 6, 3]
    sample_time: Ts
  ctrl: {type: fig02_hybrid_controller.yaml, Ts: Ts}
  drift_on: {type: Constant, value: drift}
  esc: {type: ZeroOrderHold, sample_time: Ts_esc}
  motors: {type: Motor}
  plant: {type: plant_model, geometry: "'plus'", plant_fmu: plant_fmu}
  yaw: {type: Selector, indices: 2, sample_time: Ts}
  imu: {type: IMU, seed: seed, sample_time: Ts}
  wind: {type: Wind, steady: wind_steady, gust_start: gust_start, gust_length: 2.0,
         gust_amplitude: gust_amplitude, turbulence: [0.1, 0.1, 0.05], seed: seed + 1, sample_time: Ts_env}
  wall: {type: WallTurbulence, point: [wall_x, 0, 0], normal: [-1, 0, 0], sigma_max: 2.0, decay: 0.5,
         seed: seed + 2, sample_time: Ts_env}
  forces: {type: Sum, signs: "++"}
connections:
  - mission.pos -> ctrl.target
  - mission.psi -> ctrl.psi_target
  - plant.position -> ctrl.pos, wall.position
  - plant.vel_i -> ctrl.vel_i, wind.v_drone
  - plant.euler -> yaw.in
  - yaw.out -> ctrl.psi
  - imu.gyro -> ctrl.gyro
  - imu.accel -> ctrl.accel
  - drift_on.out -> ctrl.drift_enable
  - ctrl.throttle -> esc.in
  - esc.out -> motors.throttle
  - motors.omega -> plant.omega
  - wind.force -> forces.in1
  - wall.force -> forces.in2
  - forces.out -> plant.f_dist
  - plant.rates -> imu.rates
  - plant.specific_force -> imu.specific_force
log:
  signals: [mission.pos, plant.position, plant.euler, ctrl.mode, ctrl.config, ctrl.theta_cmd, ctrl.theta_c,
            ctrl.disturbance, ctrl.u_c, ctrl.e_xb, wind.v_wind, wall.intensity, motors.omega]
  interval: 0.01
plots:
  - {title: Flight path (x-y), x: ["plant.position[0]", "mission.pos[0]"], signals: ["plant.position[1]", "mission.pos[1]"],
     xlabel: x (m), ylabel: y (m), labels: [actual, planned], equal_axes: true, file: path_xy.svg}
  - {title: Position, signals: [plant.position, mission.pos], ylabel: m, file: position.svg}
  - {title: Supervisor, signals: [ctrl.mode, ctrl.config], labels: [mode (1 Aerobatic), config (1 X)],
     file: supervisor.svg}
  - {title: Pitch, signals: [ctrl.theta_cmd, ctrl.theta_c], scale: 57.29577951308232, ylabel: deg,
     labels: [commanded, measured], file: pitch.svg}
metrics:
  - {name: waypoint_max_miss_m, kind: waypoints_max_miss, signal: plant.position, target: mission.pos,
     waypoints: [[0, 0, 1.5], [2, 0, 1.5], [2, 2, 1.5], [0, 2, 1.5], [0, 0, 1.5], [3.6, 0, 1.5], [0, 0, 1.5],
                 [0, 0, 0]]}
  - {name: altitude_rms_error_m, kind: rms_error, signal: "plant.position[2]", reference: "mission.pos[2]",
     window: [6, 55]}
  - {name: cross_track_m, kind: cross_track, signal: "plant.position[0]", y: "plant.position[1]",
     path: [[0, 0], [2, 0], [2, 2], [0, 2], [0, 0], [3.6, 0], [0, 0]], window: [6, 55]}
  - {name: max_cross_track_m, kind: max_cross_track, signal: "plant.position[0]", y: "plant.position[1]",
     path: [[0, 0], [2, 0], [2, 2], [0, 2], [0, 0], [3.6, 0], [0, 0]], window: [6, 55]}
  - {name: mode_switches, kind: switches, signal: ctrl.mode}
  - {name: config_switches, kind: switches, signal: ctrl.config}
  - {name: max_disturbance_pct, kind: max_abs, signal: ctrl.disturbance}
