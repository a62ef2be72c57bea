<!-- Not XML: an unterminated tag and stray text, as left by a broken xacro run. -->
<robot name="arm"
  link name="base" />
  this is not markup & never was <<
