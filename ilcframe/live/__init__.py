"""Live view of a running campaign over Foxglove's WebSocket protocol (``campaign.live=true``): see
:mod:`ilcframe.live.view`."""

from ilcframe.live.view import LiveExperiment, LiveView, live_experiment

__all__ = ["LiveExperiment", "LiveView", "live_experiment"]
