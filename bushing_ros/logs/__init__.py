"""Log I/O: campaign MCAP files and CSV measurements, read into `Campaign` / `TestRecord`."""
