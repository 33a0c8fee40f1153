# hexapod_motion: filled in by the movement-primitive core.
