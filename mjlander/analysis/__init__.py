"""Reading results: ``report`` (a campaign's report), ``fault_report`` (fault-study tables) and
``golden`` (terminal-state regression against recorded goldens)."""
