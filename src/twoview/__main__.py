import os
import sys

from .cli import main

code = main()
# A run stopped by Ctrl-C has been reported and its outputs handled by now; under `python -m` the interpreter
# could still report the handled interrupt as a death by SIGINT on the way out, so the status is given
# directly, after the streams are flushed.
sys.stdout.flush()
sys.stderr.flush()
os._exit(code) if code in (130, 143) else sys.exit(code)
