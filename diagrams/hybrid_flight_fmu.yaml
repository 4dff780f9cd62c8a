# yaml-language-server: $schema=../docs/diagram.schema.json
diagram: hybrid_flight_fmu
description: The same mission as hybrid_flight.yaml, co-simulated with the quadcopter plant exported as a
  standalone FMU (Model Exchange) in place of the native plant block. Build the FMU first with
  quadflow fmu export --out results/quadcopter.fmu (or pass another with --set plant_fmu="'path.fmu'").
parameters:
  plant_fmu: "'../results/quadcopter.fmu'"
solver: {method: rk4, step: 1/1050, stop: 62}
blocks:
  flight: {type: hybrid_flight.yaml, plant_model: "'plant_fmu.yaml'", plant_fmu: plant_fmu}
log:
  signals: [flight.plant.position, flight.mission.pos, flight.ctrl.mode, flight.ctrl.config]
  interval: 0.01
plots:
  - {title: Flight path (x-y) with the FMU plant, x: ["flight.plant.position[0]", "flight.mission.pos[0]"],
     signals: ["flight.plant.position[1]", "flight.mission.pos[1]"], xlabel: x (m), ylabel: y (m),
     labels: [actual, planned], equal_axes: true, file: path_xy.svg}
