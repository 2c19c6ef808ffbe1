"""Robot-side C radio decoder (``radio_decoder.c``) and its host build through cffi."""
