#!/bin/sh
# Compiler launcher: runs the compile command with -H and keeps the include tree the compiler
# prints on stderr (one line per header it reads, one dot per level of nesting) in
# <object>.includes; on failure, the compiler's messages go to stderr.
object=
previous=
for arg in "$@"; do
  if [ "$previous" = "-o" ]; then object=$arg; fi
  previous=$arg
done
"$@" -H 2>"$object.includes"
status=$?
if [ $status -ne 0 ]; then grep -v '^\.' "$object.includes" >&2; fi
exit $status
