"""The I-24 Video ("I24V") release of the seed paper as its users hold it on disk
(``../shared/I24V_FORMATS.md``): import into the project's bags and calibration, export of
tracks to the authors' formats, the camera source for the release's mkv videos."""
