"""aisc experiment, report and export: the paper's evaluation (section 6) as commands (docs/experiments.md)."""
