"""The `vectors OUT` / `models OUT [MODEL_DIR...]` command line shared by the dev comparison
scripts (draco_compare.py, texture_compare.py)."""
import os
import sys


def run(doc, write_vectors, compare_models):
    """Dispatches on sys.argv; `models` defaults to every folder of ../shared/models."""
    if len(sys.argv) >= 3 and sys.argv[1] == "vectors":
        write_vectors(sys.argv[2])
    elif len(sys.argv) >= 3 and sys.argv[1] == "models":
        root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../shared/models")
        dirs = sys.argv[3:] or sorted(os.path.join(root, x) for x in os.listdir(root))
        compare_models(sys.argv[2], dirs)
    else:
        print(doc)
        sys.exit(2)
