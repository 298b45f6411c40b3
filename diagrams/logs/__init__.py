"""MCAP logs of diagram signals: the writer, its encoders, the logger system, recovery
and the reader."""
