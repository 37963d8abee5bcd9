"""dronemule: plan UAV data-collection flights over IoT sensors with communication ranges."""
__version__ = "0.1.0"
