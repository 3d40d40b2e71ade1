"""Runtime backends: the simulated stage (default), a BeagleBone's sysfs, a serial link."""
