"""``mission review``: a flight log (.tlog of this project, any ArduPilot/MAVProxy .tlog, an
ArduPilot DataFlash .bin, a PX4 .ulg) turned into metrics per flight segment, one
self-contained interactive HTML report and ``results.json``; several logs give a side-by-side
comparison.

- ``logs``: reading and checking a log into time series on the vehicle's clock (``dataflash``:
  the vectorised .bin reader; ``ulog``: PX4 through pyulog);
- ``truth``: the plant's truth CSV (``plant-bridge --truth-log``);
- ``run``: what the log's folder says (``mission fly``'s results.json: label, law, scenario);
- ``segments``: the flight cut by mode, arming, the companion's engagement and faults, from every
  source of truth, with their disagreements;
- ``analysis``: metrics per segment (tracking, coupling, surfaces, spectra, latency, adaptation)
  and the flight's ``mission.metrics`` as ``mission fly`` computes them;
- ``flags``: segments out of the design's bounds (rate, latency, saturation);
- ``decimate``, ``plots`` and ``report``: the plotly figures, the HTML page, the atomic write;
- ``cli``: ``add_review_parser`` for the ``mission`` command.
"""


class ReviewError(ValueError):
    """A log or option a user gave that cannot be reviewed (one line, names the file)."""
