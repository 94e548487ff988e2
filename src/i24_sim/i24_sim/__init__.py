"""i24_sim: Synthetic scenarios on the I-24 geometry: SUMO traffic, drifting cameras, frames, detections, truth."""
