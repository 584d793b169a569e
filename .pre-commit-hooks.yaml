# pre-commit hooks provided by scenekit (https://pre-commit.com).
# Non-scene XML files are skipped, so `types: [xml]` is safe on any repository.
- id: scenekit-lint
  name: scenekit lint (Mitsuba scenes for Sionna RT)
  description: Check Mitsuba XML scenes for what Sionna RT would reject or get physically wrong.
  entry: scenekit lint
  language: python
  types: [xml]
  require_serial: false
- id: scenekit-lint-fix
  name: scenekit lint --fix (safe fixes only)
  description: Apply scenekit's safe fixes (legacy mat-itu_* bsdfs, unused materials and suppressions), then lint.
  entry: scenekit lint --fix
  language: python
  types: [xml]
  require_serial: false
