"""The studies behind ``docs/*.md``, one module (or module and report) per document."""
