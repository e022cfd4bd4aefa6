"""Plant-side code that one paper defines and only its scenarios use, one module per paper: a
paper's own sensor-error model (`cortes2021`, named in `mjlander.registry`, imported only when a
scenario asks for it) and quantities its claims are checked on (`canuto2013`). The paper's flight
software is in ``mjlander_controllers.<paper>``, its vehicle in ``assets/<vehicle>/``, its scenarios
in ``assets/scenarios/``."""
