# Plane suite (issue 4, thesis table D.1): the textured table alone, projector on, 17 frames 1 cm
# apart, at 45 deg from 0.5 m, as the tabletop suite looks.
# Written by hand with the tabletop suite's table material, light and projector.
# Measure: armeye sim render-suite configs/scenes/plane --out /tmp/plane && scripts/eval-depth-suite /tmp/plane
name: plane-oblique-0.5m
seed: 11
materials:
  wood_table: {texture: wood, color: [0.6, 0.43, 0.27], color2: [0.42, 0.28, 0.16], scale_m: 0.01, contrast: 0.7, specular: 0.1, shininess: 15}
  gray_table: {texture: noise, color: 0.55, color2: 0.47, scale_m: 0.01, contrast: 0.5}
lights:
  ambient: 0.283
  points:
    - {position_m: [0.2727, -0.27878, 1.7955], intensity: 0.658, reference_distance_m: 1}
projector: {position_m: [0.2164, 0.06, 1.1236], look_at_m: [0.6, 0, 0.72], fov_deg: 30, resolution_px: 512, dot_density: 0.3, intensity: 0.35, reference_distance_m: 1}
objects:
  - {name: table, role: support, shape: box, size_m: [1.2, 0.9, 0.04], position_m: [0.6, 0, 0.7], material: wood_table}
  - {name: floor, role: support, shape: plane, position_m: [0, 0, 0], material: gray_table}
trajectory: {position_m: [0.2464, 0, 1.0736], look_at_m: [0.6, 0, 0.72], step_m: 0.01, count: 17}
