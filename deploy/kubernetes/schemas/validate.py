#!/usr/bin/env python3
"""Validates Kubernetes manifests against a JSON Schema (draft 2020-12), strictly as the
schema says: for the KEDA ScaledObject, which kubernetes-validate has no definition of.

    validate.py SCHEMA FILE...

Every YAML document of every FILE is checked; each error is printed with the file, the
document's kind and name, and the path of the field in it. Exit 0 when all are valid, 1 when
one is not, 2 when the schema or a file cannot be read. Needs PyYAML and jsonschema (the venv
deploy/kubernetes/ci-setup.sh makes has both).
"""

import json
import sys

import jsonschema
import yaml


def main(argv):
    if len(argv) < 3:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    try:
        with open(argv[1], encoding="utf-8") as file:
            schema = json.load(file)
        jsonschema.Draft202012Validator.check_schema(schema)
    except (OSError, ValueError, jsonschema.SchemaError) as error:
        print(f"{argv[1]}: not a usable schema: {error}", file=sys.stderr)
        return 2
    validator = jsonschema.Draft202012Validator(schema)
    invalid = False
    for path in argv[2:]:
        try:
            with open(path, encoding="utf-8") as file:
                documents = [d for d in yaml.safe_load_all(file) if d is not None]
        except (OSError, yaml.YAMLError) as error:
            print(f"{path}: cannot be read: {error}", file=sys.stderr)
            return 2
        for document in documents:
            name = f"{document.get('kind')}/{(document.get('metadata') or {}).get('name')}"
            errors = sorted(validator.iter_errors(document), key=lambda e: list(e.absolute_path))
            for error in errors:
                field = ".".join(str(p) for p in error.absolute_path) or "(the document)"
                print(f"ERROR {path}: {name}: {field}: {error.message}")
            if errors:
                invalid = True
            else:
                print(f"INFO {path}: {name} is valid")
    return 1 if invalid else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
