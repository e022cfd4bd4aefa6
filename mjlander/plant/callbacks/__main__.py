"""``python -m mjlander.plant.callbacks``: write the object files of the plant's compiled functions
for this environment into ``mjlander/plant/callbacks/shipped/`` (run in the locked environment,
``requirements/``, after a change to any module of ``compiled.COMPILED_FROM``; the wheel carries
them, and tests/plant/test_machine_code.py checks that they are today's)."""

from mjlander.plant.callbacks import compiled, machine_code

machine_code.ship({compiled.recipe(name): compiled.function_ir(name) for name in compiled.FUNCTIONS})
