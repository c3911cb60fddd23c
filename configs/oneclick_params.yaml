# armeye one-click segmentation parameters (thesis chapter 4 and the bk2010 baseline):
# `armeye segment --seed U,V --oneclick-params`, `armeye eval segment-suite --oneclick-params`,
# armeyed's daemon.processing.oneclick_params. A map of key: number (SetOneClickOption in
# perception/segment_oneclick.hpp); keys left out keep their defaults. These are the
# OneClickOptions defaults, every key (a unit test keeps this file equal to them). The
# chapter-3 baseline's parameters are in segment_params.yaml (--params).
# initialisation (4.1): object seed radius, background ring, work window
object_seed_radius_m: 0.025
ch4_object_seed_radius_m: 0.0275
background_inner_m: 0.12
background_outer_m: 0.15
crop_margin_px: 12
seed_search_px: 10
# energy (eqs. 4.1, 4.4) and iteration
T: 0.014
nu: 0.1
max_iterations: 12
converged_fraction: 0.01
# features (3.4 / 4.2)
features_median_ksize: 5
features_texture_smooth_sigma_px: 8
features_patch_norm_sigma_px: 15
features_curvature_half_window_px: 4
features_curvature_min_points: 12
texture_dims: 3
texture_downsample: 4
depth_median_ksize: 5
# Boulch-Marlet Hough normals (theta, eq. 4.11)
normals_half_window_px: 3
normals_triangles: 16
normals_bins: 16
normals_min_points: 8
normals_min_edge_fraction: 0.15
# region models: kernel density estimates, Li-Griffiths ellipsoid (4.3, appendix C)
kde_bins: 32
kde_bandwidth_bins: 1
kde_max_samples: 20000
ellipsoid_k_min: 4
ellipsoid_k_max: 6
ellipsoid_k_step: 2
ellipsoid_min_points: 10
ellipsoid_weight: 1
ellipsoid_min_sigma_fraction: 1
max_feature_llr: 10
background_window_px: 60
# supporting plane (beyond the thesis; the dominant plane of bk2010): band (0 = off), max tilt,
# RANSAC threshold, locally optimised RANSAC (0/1), object seed clipped below this share of its height
support_inlier_m: 0.004
support_max_tilt_deg: 45
support_min_ring_share: 0.2
support_fit_m: 0.0025
support_lo_ransac: 1
# no plane passes the ring test: the plane holding this share of the inner sphere's points is the
# support (a raised platform; only its band is hard background; 0 = off)
support_near_min_share: 0.35
support_seed_clip_share: 0.5
# a flat object: the band is min(support_inlier_m, clip share x the seed's height) when at least
# this (0 = off: the band is support_inlier_m); inside the object seed's sphere the band is hard
# background farther than support_seed_gap_m from the clipped seed (0 = off)
support_min_band_m: 0.001
support_seed_gap_m: 0.006
ellipsoid_support_feet: 0
# pairwise (eq. 4.4): factor on the weight of concave-junction edges (1 = the thesis)
concave_weight_scale: 0.6
# occluding contours: edges with a depth step above depth_step_m (0 = off) weigh times the scale
depth_step_m: 0.02
depth_step_weight_scale: 0.1
# other objects' chapter-3 plane seeds (segment_params.yaml) are hard background unless they hold
# this share of the object seed (0 = off)
other_seed_min_share: 0.02
# ... and a seed reaching into the object seed with more than this many times the pixels of the
# seed holding most of it is another object's; the object seed is cut at it (0 = off)
other_seed_max_size_ratio: 3
# 1: the first region also holds the clicked object's own plane seeds (those above the share)
own_seed_first_region: 1
# a piece of another object's seed whose mean appearance + texture LLR under the first models is
# below minus this is the clicked object's (0 = off)
other_seed_readmit_llr: 6.5
# a neighbour sharing the clicked object's plane seed beyond its whole, level top (two cans side by
# side): band of the top face (0 = off), largest open share of its outline, least seed height
own_seed_top_band_m: 0.003
own_seed_top_max_open: 0.3
own_seed_top_min_height_m: 0.055
# distance metric learning (4.4, eqs. 4.12-4.17)
dml_mu: 100
dml_eta: 0.05
dml_iterations: 40
dml_tolerance: 1e-6
dml_max_triplets: 2000
dml_background_share: 0
# failure detection (figures 4.11, 4.12)
collapse_fraction: 0.5
spill_fraction: 0.5
growth_factor: 1.3
growth_window: 2
# Bjorkman-Kragic 2010 baseline (--method bk2010)
bk_iterations: 5
bk_smoothness: 2
bk_plane_sigma_m: 0.004
bk_colour_bins: 8
