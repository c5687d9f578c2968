"""The ``glovebox`` command line: argument parsing, printing, the demos, figures and video.

May import everything; nothing imports it.
"""
