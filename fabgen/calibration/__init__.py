"""The calibration stage: coupons to print, and the user's measurements of them made into a material table.

- :mod:`.plan`: the coupons' shapes from the design's module, and the masses to hang on each;
- :mod:`.coupons`: ``fabgen calibrate coupons``: parts, plates (fabrication's own), manifest, sheet;
- :mod:`.sheet`: what the instruction sheet and the CSV templates say;
- :mod:`.measurements`: reading the measurement CSVs, every problem one line naming row and column;
- :mod:`.fit`: ``fabgen calibrate fit``: k per coupon (the elastica), per infill level, the table;
- :mod:`.friction`: ``fabgen calibrate friction``: mu per channel by the capstan equation;
- :mod:`.photo`: ``fabgen calibrate photo``: the lever's angle from two ArUco markers (optional OpenCV).
"""
