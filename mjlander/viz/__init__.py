"""What a user watches: ``recording`` (the Rerun recorder), ``rerun_layout`` (its default
blueprint) and ``progress`` (the live progress line of a run)."""
