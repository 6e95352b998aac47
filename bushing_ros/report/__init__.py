"""Reports: matplotlib figures (Agg backend, PNG), CSV tables and markdown, one per report."""
