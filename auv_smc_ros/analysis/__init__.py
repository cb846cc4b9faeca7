"""Plots, robustness campaign and reports."""
