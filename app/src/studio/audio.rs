//! The speech of the clip on screen, played in step with the timeline: on the sound device
//! through rodio, whose playing position is then the clock the frame follows; with no device
//! (or before one is opened) a silent clock that runs as the sound would, and a line that
//! says so.

use std::sync::Arc;
use std::time::Duration;

use engine::speech::Audio;

/// The sound device and the player on it.
struct Device {
    /// Keeps the output stream open.
    _sink: rodio::MixerDeviceSink,
    player: rodio::Player,
}

/// Plays the speech and keeps the playback clock.
pub struct SpeechPlayer {
    device: Option<Device>,
    /// What the user is told about the sound.
    status: String,
    /// The speech loaded (none for a file's clip).
    audio: Option<Arc<Audio>>,
    /// The clock, seconds into the speech: the device's position while it plays the speech,
    /// else advanced by the frame time at the playback speed.
    position: f64,
    playing: bool,
    speed: f64,
}

impl SpeechPlayer {
    /// A player without a device: the clock runs silently.
    pub fn silent(why: &str) -> SpeechPlayer {
        SpeechPlayer {
            device: None,
            status: format!("sound: {why}; playing silently"),
            audio: None,
            position: 0.0,
            playing: false,
            speed: 1.0,
        }
    }

    /// A player on the default sound device, or a silent one that says why there is none.
    pub fn open() -> SpeechPlayer {
        match rodio::DeviceSinkBuilder::open_default_sink() {
            Ok(mut sink) => {
                // rodio prints a line when the stream is dropped; the studio says nothing then.
                sink.log_on_drop(false);
                let player = rodio::Player::connect_new(sink.mixer());
                player.pause();
                SpeechPlayer {
                    device: Some(Device {
                        _sink: sink,
                        player,
                    }),
                    status: "sound: the default output device".into(),
                    ..SpeechPlayer::silent("")
                }
            }
            Err(e) => SpeechPlayer::silent(&format!("no audio device ({e})")),
        }
    }

    /// What the user is told about the sound.
    pub fn status(&self) -> &str {
        &self.status
    }

    /// Whether a sound device plays the speech.
    pub fn has_device(&self) -> bool {
        self.device.is_some()
    }

    /// The speech loaded.
    pub fn audio(&self) -> Option<&Arc<Audio>> {
        self.audio.as_ref()
    }

    /// The clock: seconds into the speech.
    pub fn position(&self) -> f64 {
        self.position
    }

    /// Loads the speech of a new clip (none: silence), at `at` seconds, paused or playing as
    /// before. The same speech again changes nothing.
    pub fn load(&mut self, audio: Option<Arc<Audio>>, at: f64) {
        let same = match (&self.audio, &audio) {
            (Some(a), Some(b)) => Arc::ptr_eq(a, b),
            (None, None) => true,
            _ => false,
        };
        if same {
            return;
        }
        self.audio = audio;
        if let Some(device) = &self.device {
            device.player.clear();
        }
        self.queue_speech();
        self.seek(at);
    }

    /// Puts the speech on the device's player when it holds none (at the start, or after it
    /// played to its end).
    fn queue_speech(&self) {
        let (Some(device), Some(audio)) = (&self.device, &self.audio) else {
            return;
        };
        if !device.player.empty() {
            return;
        }
        let (Some(rate), Some(channels)) = (
            std::num::NonZeroU32::new(audio.sample_rate),
            std::num::NonZeroU16::new(1),
        ) else {
            return;
        };
        device.player.append(rodio::buffer::SamplesBuffer::new(
            channels,
            rate,
            audio.samples.clone(),
        ));
        device.player.set_speed(self.speed as f32);
        if !self.playing {
            device.player.pause();
        }
    }

    /// Moves the clock (and the sound) to `at` seconds.
    pub fn seek(&mut self, at: f64) {
        self.position = at.max(0.0);
        self.queue_speech();
        if let Some(device) = &self.device
            && self.within_speech(self.position)
        {
            // A failed seek leaves the sound where it was; the clock moved all the same.
            let _ = device
                .player
                .try_seek(Duration::from_secs_f64(self.position));
        }
    }

    fn within_speech(&self, at: f64) -> bool {
        self.audio.as_ref().is_some_and(|a| at < a.duration())
    }

    /// Starts the sound and the clock at `at` seconds.
    pub fn play(&mut self, at: f64) {
        self.playing = true;
        self.seek(at);
        if let Some(device) = &self.device
            && self.within_speech(self.position)
        {
            device.player.play();
        }
    }

    /// Stops the sound and the clock where they are.
    pub fn pause(&mut self) {
        self.playing = false;
        if let Some(device) = &self.device {
            device.player.pause();
        }
    }

    /// Plays faster or slower (the sound's pitch follows, as a tape's would).
    pub fn set_speed(&mut self, speed: f64) {
        self.speed = speed;
        if let Some(device) = &self.device {
            device.player.set_speed(speed as f32);
        }
    }

    /// The clock after `dt` seconds of wall time: the device's playing position while it
    /// plays the speech, else the last position moved on at the playback speed.
    pub fn advance(&mut self, dt: f64) -> f64 {
        if !self.playing {
            return self.position;
        }
        let sounding = self.device.as_ref().filter(|d| !d.player.empty());
        match sounding {
            Some(device) if self.within_speech(self.position) => {
                self.position = device.player.get_pos().as_secs_f64();
            }
            _ => self.position += dt * self.speed,
        }
        self.position
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn speech(seconds: f64) -> Arc<Audio> {
        Arc::new(Audio {
            sample_rate: 16_000,
            samples: vec![0.0; (seconds * 16_000.0) as usize],
        })
    }

    #[test]
    fn the_silent_clock_runs_only_while_playing_at_the_playback_speed() {
        let mut p = SpeechPlayer::silent("no device here");
        assert!(p.status().contains("playing silently"));
        p.load(Some(speech(3.0)), 0.0);
        assert_eq!(p.advance(0.5), 0.0, "paused");
        p.set_speed(2.0);
        p.play(1.0);
        assert!((p.advance(0.25) - 1.5).abs() < 1e-12);
        p.pause();
        assert!((p.advance(1.0) - 1.5).abs() < 1e-12);
        p.seek(0.2);
        assert_eq!(p.position(), 0.2);
        // Other speech moves the clock to where it is loaded.
        p.load(Some(speech(2.0)), 0.0);
        assert_eq!(p.position(), 0.0);
    }
}
