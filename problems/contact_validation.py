"""``python -m problems.contact_validation``: contact estimation on every shared motion file, scored (the command lives in :mod:`problems.contact.validation`)."""

from problems.contact.validation import main

if __name__ == "__main__":
    raise SystemExit(main())
