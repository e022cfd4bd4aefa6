"""Flight software for mjlander. Nothing here imports MuJoCo: a controller sees a `SensorPacket`
and returns an `ActuatorCommand` (see `controllers.api`)."""
