"""``mission review``: a flight log (.tlog of this project, any ArduPilot/MAVProxy .tlog, an
ArduPilot DataFlash .bin) turned into metrics per flight segment, one self-contained HTML report
and ``results.json``; several logs give a side-by-side comparison.

- ``logs``: reading and checking a log into time series on the vehicle's clock;
- ``truth``: the plant's truth CSV (``plant-bridge --truth-log``);
- ``segments``: the flight cut by mode, arming, the companion's engage/disengage and faults;
- ``analysis``: metrics per segment (tracking, coupling, surfaces, spectra, latency, adaptation);
- ``plots`` and ``report``: the figures, the HTML page, the atomic write of the outputs;
- ``cli``: ``add_review_parser`` for the ``mission`` command.
"""


class ReviewError(ValueError):
    """A log or option a user gave that cannot be reviewed (one line, names the file)."""
