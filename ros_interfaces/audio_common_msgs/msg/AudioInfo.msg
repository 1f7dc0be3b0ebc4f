# The layout of the audio on the matching AudioData topic.
# Number of interleaved channels.
uint8 channels
# Samples per second of one channel [Hz].
uint32 sample_rate
# Sample format, such as S16LE (GStreamer names).
string sample_format
# Bit rate of a compressed coding [bit/s]; 0 for raw PCM.
uint32 bitrate
# Coding of the data, such as wave (raw PCM) or mp3.
string coding_format
