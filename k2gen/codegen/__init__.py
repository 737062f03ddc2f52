"""From a ControllerSpec to the files of ``generated/<prefix>/``: emit, context, render, write."""
