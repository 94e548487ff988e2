"""i24_redact: privacy redaction of camera frames (seed App. 7-8), ROS-free core.

* :mod:`~i24_redact.polygons`: the redactions file (virtual masks, time-ranged polygons);
* :mod:`~i24_redact.plates`: licence-plate regions from 3D boxes in pixels;
* :mod:`~i24_redact.redactor`: one frame redacted (masks, polygons, plates);
* :mod:`~i24_redact.redact_bag`: a recorded bag's images redacted (``i24-redact``);
* ``nodes/``: the ``i24-redactor`` node (rclpy).
"""
