"""The plant: the vehicle and its world as MuJoCo steps them, built from ``config`` (what it reads
of a scenario). ``physics`` (the model and its state; its parts ``model_index``, the names' ids,
``ground_contact`` and ``fault_effects``), ``model`` (the MJCF scene), ``callbacks`` (the compiled
passive-force callback and its context), ``gravity`` and ``gravity_files``, ``planets``,
``atmosphere``, ``actuators``, ``sensors`` (the packet a controller reads) and ``instruments``,
``terrain`` and ``planet_terrain`` (the ground), ``mujoco_log``. It imports nothing of the loop
(``mjlander.sim``) that drives it."""
