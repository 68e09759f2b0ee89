<?xml version="1.0"?>
<!-- An empty CF area type table, for cfchecks offline (tests/test_conformance.py): mesc
     writes no area_type attribute, so no entry is needed (one would be reported as an
     error). -->
<area_type_table>
   <version_number>none</version_number>
   <date>none</date>
</area_type_table>
