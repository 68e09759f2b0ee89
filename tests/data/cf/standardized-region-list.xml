<?xml version="1.0"?>
<!-- An empty CF standardized region list, for cfchecks offline (tests/test_conformance.py):
     mesc writes no region variable, so no entry is needed (one would be reported as an
     error). -->
<standard_region_list>
   <version_number>none</version_number>
   <date>none</date>
</standard_region_list>
