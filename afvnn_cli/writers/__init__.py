"""Writers consume the per-frame record: CSV (here), MCAP and PNG."""

from afvnn_cli.writers.base import RunInfo, Sink
from afvnn_cli.writers.csv_writer import CSVWriter

__all__ = ["CSVWriter", "RunInfo", "Sink"]
