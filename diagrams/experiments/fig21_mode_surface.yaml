# yaml-language-server: $schema=../../docs/diagram.schema.json
diagram: fig21_mode_surface
description: Paper Fig. 21 - the fuzzy supervisor's mode output (0 Extra Stable, 1 Aerobatic; centroid before
  the hysteresis) over commanded roll and pitch (deg), at a low disturbance (0 %). Drawn from
  diagrams/supervisor.fis by runner.paper.fis_tools.fis_surface; nothing is simulated.
experiment:
  kind: fis_surface
  figure: 21
  title: supervisor mode over commanded roll and pitch
  file: ../supervisor.fis
  inputs: [roll_cmd, pitch_cmd]
  output: mode
  fixed: {disturbance: 0}
blocks:
  unused: {type: Constant, value: 0}    # the loader needs one block; a fis_surface experiment simulates nothing
