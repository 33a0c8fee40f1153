"""The hexapod project's Python tools: run, report, replay, export, animate, spy, bench."""
