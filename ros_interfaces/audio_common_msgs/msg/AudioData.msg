# One chunk of raw audio bytes; its layout is given by an AudioInfo on a separate topic.
uint8[] data
