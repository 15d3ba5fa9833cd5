"""Output: tables for the terminal, JSON files, (later) plots and reports."""
