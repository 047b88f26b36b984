"""Episode logs in MCAP: schema, writer, reader, tools, the recorder that connects an episode to a
writer, and replays into videos and plots. Imports `omniq.sim` only."""

from omniq.logs.reader import EpisodeLog, TruncatedLogWarning, read_episode
from omniq.logs.schema import StepRecord
from omniq.logs.tools import Recovery, describe, recover, salvage
from omniq.logs.writer import EpisodeLogWriter

__all__ = [
    "EpisodeLog",
    "EpisodeLogWriter",
    "StepRecord",
    "TruncatedLogWarning",
    "describe",
    "read_episode",
    "recover",
    "salvage",
    "Recovery",
]
