"""Offline linking of a tracker's tracklets into trajectories, and their smoothing (#19).

:mod:`.smoother` is a Rauch-Tung-Striebel smoother of the trackers' Kalman model,
:mod:`.tracklets` the tracklets of a tracks table and their ends, :mod:`.linker` the
min-cost matching of tracklet ends to tracklet starts, :mod:`.relink` the whole stage on a
tracks table, a list of frames or a bag.
"""
