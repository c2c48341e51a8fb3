"""
Identification: fit a scene to recordings of an arm, without ROS.

The layer sits between sim/ and bag/ (model < planning < sim < identify <
bag < nodes < tools): it steps the simulator's own engine and takes the
recorded signals as plain arrays (signals.Recording); bag/signals.py reads
them from MCAP and tools/identify.py is the command line.  docs/identify.md
gives the workflow and which parameter comes from which step.
"""
