# yaml-language-server: $schema=../../docs/diagram.schema.json
diagram: fig22_config_surface
description: Paper Fig. 22 - the fuzzy supervisor's configuration output (0 Plus, 1 X; centroid before the
  hysteresis) over commanded roll and pitch (deg), at a low disturbance (0 %). Drawn from
  diagrams/supervisor.fis by runner.paper.fis_tools.fis_surface; nothing is simulated.
experiment:
  kind: fis_surface
  figure: 22
  title: supervisor configuration over commanded roll and pitch
  file: ../supervisor.fis
  inputs: [roll_cmd, pitch_cmd]
  output: config
  fixed: {disturbance: 0}
blocks:
  unused: {type: Constant, value: 0}    # the loader needs one block; a fis_surface experiment simulates nothing
