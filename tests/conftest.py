import os
import sys

# tests import their compiled test problems from this folder
sys.path.insert(0, os.path.dirname(__file__))
