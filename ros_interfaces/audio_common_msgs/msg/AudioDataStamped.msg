# A chunk of raw audio with the time of its first sample.
std_msgs/Header header
AudioData audio
