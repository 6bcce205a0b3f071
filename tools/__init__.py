"""Developer tools of the weldpath repository; not part of the installed package."""
