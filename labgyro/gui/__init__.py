"""The Qt side of labgyro: the operator GUI and figures rendered to PNG (the only Qt users)."""
