"""Flight software for mjlander. Nothing here imports MuJoCo: a controller sees a `SensorPacket`
and returns an `ActuatorCommand` (see `mjlander_controllers.api`)."""
