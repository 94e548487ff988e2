"""Homography re-estimation (seed App. 2) and drift metrics (App. 3).

Modules, in pipeline order: ``background`` (1-minute frame averages), ``image_match``
(SIFT-FLANN image-to-image homography with sanity limits), ``rediscover`` (lane-marking
corners found again, one instant's homography), ``smoothing`` (static, dynamic, online series),
``series`` (records for the homography service), ``metrics`` (drift and fitness).
"""
