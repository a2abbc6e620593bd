"""bringup's library: which nodes a run has (``selection``), starting and supervising them (``supervisor``)."""
