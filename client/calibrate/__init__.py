"""``aisc calibrate``: find controller params whose mean idiotypic difference rate e lands in a
target band (section 5.1 of the paper), on calibration trials the experiment does not run."""

from ais.client.calibrate.search import CalibrationResult, CalibrationSpec, calibrate, calibration_seed, measure

__all__ = ["CalibrationResult", "CalibrationSpec", "calibrate", "calibration_seed", "measure"]
