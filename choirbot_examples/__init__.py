"""Runnable examples of the choirbot toolbox and their entry points."""
