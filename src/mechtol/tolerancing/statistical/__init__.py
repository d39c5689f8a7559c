"""Statistical tolerancing: the reject rate of a table and the largest table that meets a
reject-rate target (docs/statistical.md)."""
