# One shared library per plugin family.
