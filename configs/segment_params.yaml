# armeye segmentation parameters (armeye segment / eval segment --params; armeye learn writes
# this format). These are the SegmentParams defaults. T and nu were set by hand on the simulated
# tabletop suite's training half with ground-truth depth; `armeye learn` (thesis 3.6) on the
# same half did not yet improve on them (docs/seg.md, "Learning").
T: 0.05
nu: 4
median_ksize: 5
color_space: 0
texture_smooth_sigma_px: 8
patch_norm_sigma_px: 15
curvature_half_window_px: 4
curvature_min_points: 12
histogram_bins: 8
histogram_prior: 0.5
texture_dims: 3
texture_components: 5
curvature_components: 2
gmm_max_samples: 3000
gmm_iterations: 12
background_window_px: 80
boundary_dilate_px: 2
band_px: 10
min_seed_px: 120
max_seed_fraction: 0.2
min_depth_gradient: 0.01
min_neg_curvature: 0.01
seed_erode_px: 1
texture_offset_px: 3
keep_seed_component: 1
# pairwise rho (eq. 3.31): the depth component on, the curvature component off (docs/seg.md)
pairwise_depth: 1
pairwise_curvature: 0
min_boundary_px: 40
depth_median_ksize: 5
min_object_px: 400
# seeds: 1 = supporting plane (default), 0 = the thesis' closed contours (3.3)
seed_method: 1
plane_iterations: 300
plane_sample_step_px: 4
plane_inlier_m: 0.006
plane_height_sigmas: 3
plane_min_height_m: 0.004
plane_max_height_m: 0.5
plane_support_min_area_m2: 0.03
plane_max_planes: 2
plane_split_dilate_px: 2
plane_background_gap_px: 5
# the gap from the candidates grown by the pixels above this height (m) within the reach (px) and
# connected to them (low rims; 0 = off: test boundary 3.23 -> 2.98 px at 0.002 / 6, train F1 -0.001)
plane_background_low_height_m: 0
plane_background_low_reach_px: 6
# a candidate region whose mean depth confidence is lower seeds no object (ignored without a
# confidence: ground-truth or RGB-D depth)
seed_min_confidence: 0.93
plane_neck_ratio: 2
plane_neck_min_core_px: 300
plane_merge_max_edge_fraction: 0.35
plane_merge_gap_px: 6
plane_merge_rim_max_edge_fraction: 0.6
plane_merge_rim_min_curvature: 0.001
# merge order and conflicts (docs/seg.md, session 9): no merge unless one seed bends convex toward
# the other (bend > plane_merge_min_bend); rims bending more than plane_merge_rim_min_bend first
plane_merge_min_bend: 0
plane_merge_rim_min_bend: 0.01
# a seed floating higher than plane_merge_float_m, its ring (6-18 px around it) at least
# plane_merge_front_ring_fraction above the table and plane_merge_front_min_share one other seed,
# nearer the camera than that seed and rising less than plane_merge_front_max_rise_m above it,
# joins that seed (a mug's handle in front of its body; 0 = off)
plane_merge_float_m: 0.01
plane_merge_front_ring_fraction: 0.85
plane_merge_front_min_share: 0.2
plane_merge_front_max_rise_m: 0.03
# seeds holding two box tops of different heights are split (seen from above: flat plateaus of
# the largest height above the dominant plane on a grid of plane_plateau_cell_m cells, grouped by
# height where they rise by plane_plateau_min_step_m or more, each group's eroded plateaus
# covering plane_plateau_min_area_m2, the lower ones not walled in; docs/seg.md, session 12;
# plane_plateau_cell_m 0 = off)
plane_plateau_cell_m: 0.005
plane_plateau_min_area_m2: 0.0003
plane_plateau_min_step_m: 0.01
