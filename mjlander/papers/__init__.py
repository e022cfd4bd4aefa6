"""Plant models that one paper defines and only its scenarios use (a paper's own sensor-error
description), one module per paper. Each is named in `mjlander.registry` and imported only when a
scenario asks for it; the paper's flight software is in ``mjlander_controllers.<paper>``, its vehicle
in ``assets/<vehicle>/``, its scenarios in ``assets/scenarios/``."""
