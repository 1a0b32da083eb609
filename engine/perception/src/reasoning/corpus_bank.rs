//! The utterances the v1 procedural corpus (`corpus::synth`) is written with: the template
//! reasoner's banks as they were when the embedded v1 models were trained, with `{topic}` and
//! `{echo}` (the learner's first words) as slots. A corpus is training data: its sentences stay
//! fixed so that `rgvlmd corpus synth` still writes the corpus those models learnt from, while
//! the live reasoner's banks answer the learner.

use engine_core::acts::TeachingAct;

/// The v1 corpus's utterances of an act.
pub(crate) fn corpus_bank(act: TeachingAct) -> &'static [&'static str] {
    match act {
        TeachingAct::Praise => &[
            "Well done, that is exactly right.",
            "Great work on {topic}, you got it.",
            "Yes, {echo}, that is a good way to see it.",
            "Excellent, you are really getting the hang of {topic}.",
        ],
        TeachingAct::Hint => &[
            "Here is a small hint: look again at the first step.",
            "Think about what {topic} asks you to keep the same.",
            "You said {echo}; check that part once more.",
            "Try drawing it out, it often makes {topic} clearer.",
        ],
        TeachingAct::Explain => &[
            "Let me explain {topic} step by step.",
            "First we set up the problem, then we solve one part at a time.",
            "The key idea in {topic} is to break it into smaller pieces.",
            "Here is how it works: each step builds on the one before.",
        ],
        TeachingAct::Checkin => &[
            "How are you feeling about {topic} so far?",
            "Does that make sense to you?",
            "Are you still with me?",
            "Shall we take a quick look at where you are?",
        ],
        TeachingAct::SlowDown => &[
            "Let us slow down and take a deep breath.",
            "There is no rush, we can take this one step at a time.",
            "It is fine to feel stuck; let us pause for a moment.",
            "Take your time, we will go through {topic} calmly.",
        ],
        TeachingAct::Challenge => &[
            "Now try a harder one.",
            "Ready for a challenge? Try the next problem on your own.",
            "Can you solve one like it without my help?",
            "Let us push a little further with {topic}.",
        ],
        TeachingAct::Neutral => &[
            "Okay, let us keep going with {topic}.",
            "Alright, here is the next part.",
            "Let us move on to the next question.",
        ],
        TeachingAct::Unclear => &[
            "I am not quite sure how you are doing; tell me more.",
            "Could you say a bit more about {echo}?",
            "Let me check: how did that last part go for you?",
        ],
    }
}
