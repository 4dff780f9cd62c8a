# yaml-language-server: $schema=../../docs/diagram.schema.json
diagram: fig23_config_disturbance
description: Paper Fig. 23 - the fuzzy supervisor's configuration output (0 Plus, 1 X; centroid before the
  hysteresis) over the disturbance percentage, with level commands (roll = pitch = 0 deg). Drawn from
  diagrams/supervisor.fis by runner.paper.fis_tools.fis_surface; nothing is simulated.
experiment:
  kind: fis_surface
  figure: 23
  title: supervisor configuration over the disturbance
  file: ../supervisor.fis
  inputs: [disturbance]
  output: config
  fixed: {pitch_cmd: 0, roll_cmd: 0}
blocks:
  unused: {type: Constant, value: 0}    # the loader needs one block; a fis_surface experiment simulates nothing
