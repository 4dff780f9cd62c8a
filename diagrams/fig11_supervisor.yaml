# yaml-language-server: $schema=../docs/diagram.schema.json
diagram: fig11_supervisor
description: Paper Fig. 11 - the fuzzy supervisor. Commanded pitch and roll (converted from rad to deg, as the
  paper's membership functions are in degrees) and the EKF's disturbance percentage go into the Mamdani system
  of diagrams/supervisor.fis; hysteresis with a minimum dwell time turns its outputs into the flight mode
  (0 Extra Stable, 1 Aerobatic) and the airframe configuration (0 Plus, 1 X). The commands are judged about
  the airframe's axes (frame_angle is the yaw of their control frame, ControlFrame.alpha), whichever
  configuration flies.
parameters:
  Ts: 1/50             # supervisor rate (s)
  dwell: 0.5           # s a choice is held after a switch 
  fixed_mode: -1       # -1 chosen by the FIS; 0 Extra Stable or 1 Aerobatic held (experiments)
  fixed_config: -1     # -1 chosen by the FIS; 0 Plus or 1 X held
  rules: "'supervisor.fis'"   # the rule base (a .fis file relative to this diagram): the paper's by default
inports:
  pitch_cmd: {doc: commanded pitch (rad)}
  roll_cmd: {doc: commanded roll (rad)}
  disturbance: {doc: disturbance (%)}
  frame_angle: {value: 0, doc: yaw of the commands' control frame relative to the airframe (rad)}
outports: [mode, config, mode_level, config_level]
blocks:
  pitch_deg: {type: Gain, gain: deg(1), sample_time: Ts}
  roll_deg: {type: Gain, gain: deg(1), sample_time: Ts}
  flc: {type: FlightSupervisor, file: rules, dwell: dwell, fixed_mode: fixed_mode,
        fixed_config: fixed_config, sample_time: Ts}
connections:
  - in.pitch_cmd -> pitch_deg.in
  - in.roll_cmd -> roll_deg.in
  - pitch_deg.out -> flc.pitch_cmd
  - roll_deg.out -> flc.roll_cmd
  - in.disturbance -> flc.disturbance
  - in.frame_angle -> flc.frame_angle
  - flc.mode -> out.mode
  - flc.config -> out.config
  - flc.mode_level -> out.mode_level
  - flc.config_level -> out.config_level
log: [flc.mode, flc.config]
