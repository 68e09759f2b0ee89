<?xml version="1.0"?>
<!-- An excerpt of the CF Standard Name Table, version 93 (2026-03-17), for cfchecks
     offline (tests/test_conformance.py): its header and, verbatim, the entries of the
     standard names that mesc writes. A standard name missing here is reported as an
     error by the test: add its entry from the full table. -->
   <standard_name_table xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="https://cfconventions.org/Data/schema-files/cf-standard-name-table-2.0.xsd">
   <version_number>93</version_number>
   <conventions>CF-StandardNameTable-93</conventions>
   <first_published>2026-03-17T10:53:20Z</first_published>
   <last_modified>2026-03-17T10:53:20Z</last_modified>
   <institution>Centre for Environmental Data Analysis</institution>
   <contact>support@ceda.ac.uk</contact>

   <entry id="platform_name">
      <canonical_units></canonical_units>
      <description>A variable with the standard name of platform_name contains strings which help to identify the platform from which an observation was made. For example, this may be a geographical place name such as &quot;South Pole&quot; or the name of a meteorological observing station. A &quot;platform&quot; is a structure or vehicle that serves as a base for mounting sensors. Platforms include, but are not limited to, satellites, aeroplanes, ships, buoys, instruments, ground stations, and masts.</description>
   </entry>
   <entry id="time">
      <canonical_units>s</canonical_units>
      <description></description>
   </entry>

</standard_name_table>
