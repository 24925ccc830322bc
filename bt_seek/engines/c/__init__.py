"""The C back end: a compiled tree as portable C99, for the drone's own microcontroller and for
``bt-seek run --engine c`` (:mod:`.generate`, :mod:`.build`, :mod:`.host`; a behaviour's C form is a
:class:`~bt_seek.CForm`, :mod:`.forms`)."""
