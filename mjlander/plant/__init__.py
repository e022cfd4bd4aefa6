"""The plant: the vehicle and its world as MuJoCo steps them. ``physics`` (the model and its state),
``model`` (the MJCF scene), ``callbacks`` (the compiled passive-force callback and its context),
``gravity`` and ``gravity_files``, ``planets``, ``atmosphere``, ``actuators``, ``sensors`` (the
packet a controller reads) and ``instruments``, ``terrain`` and ``planet_terrain`` (the ground),
``mujoco_log``."""
