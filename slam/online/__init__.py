"""The online mode: the smoother's factors fed to GTSAM's incremental fixed-lag smoother
as samples arrive (sources -> reorder -> estimator -> map, steps, predicted pose)."""
