"""What a user watches: ``recording`` (the Rerun recorder; the meshes, the static scene and the
time series it logs in ``rerun_meshes``, ``rerun_scene`` and ``rerun_series``), ``rerun_layout``
(its default blueprint) and ``progress`` (the live progress line of a run)."""
