"""Reference MFCC and log-mel of a WAV file with python_speech_features, as JSON.

Usage: python speech_features_reference.py FILE.wav
Settings match engine::speech::FeatureParams::default(): 30 frames/s, 50 ms rectangular window,
nfft 2048, 64 mel filters, 40 MFCCs, pre-emphasis 0.97, lifter 22, no energy replacement.
"""
import json
import sys
import wave

import numpy
from python_speech_features import logfbank, mfcc

with wave.open(sys.argv[1]) as w:
    rate = w.getframerate()
    channels = w.getnchannels()
    raw = numpy.frombuffer(w.readframes(w.getnframes()), dtype=numpy.int16).astype(numpy.float64)
signal = raw.reshape(-1, channels).mean(axis=1) / 32768.0
common = dict(samplerate=rate, winlen=0.05, winstep=1.0 / 30.0, nfilt=64, nfft=2048, preemph=0.97)
cepstra = mfcc(signal, numcep=40, ceplifter=22, appendEnergy=False, **common)
mel = logfbank(signal, **common)
print(json.dumps({"mfcc": cepstra.tolist(), "log_mel": mel.tolist()}))
