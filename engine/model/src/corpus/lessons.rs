//! The speech of the second procedural corpus: teaching sentences composed from a grammar
//! over eight lesson topics, per teaching act, in statement, question and exclamation forms.
//! Every sentence frame has an index, and frames, like topics, belong to one split, so
//! that test speech holds sentences no training clip has.

use super::split::Split;
use engine_core::acts::TeachingAct;
use engine_core::rng::Rng;

/// A lesson topic: the concepts, facts and steps its sentences are made of.
#[derive(Debug, Clone, Copy)]
pub struct Topic {
    /// What the lesson is about.
    pub name: &'static str,
    concepts: &'static [&'static str],
    facts: &'static [&'static str],
    steps: &'static [&'static str],
}

/// The topics; [`TEST_TOPIC`] and [`DEV_TOPIC`] name the ones only those splits use.
pub const TOPICS: [Topic; 8] = [
    Topic {
        name: "fractions",
        concepts: &[
            "the denominator",
            "the numerator",
            "equivalent fractions",
            "a common denominator",
            "mixed numbers",
        ],
        facts: &[
            "the denominator tells us how many equal parts make one whole",
            "the numerator counts the parts we actually take",
            "two fractions are equal when they cover the same amount",
            "we can only add fractions once their parts are the same size",
            "a bigger denominator means each part is smaller",
        ],
        steps: &[
            "compare the denominators first",
            "multiply the top and the bottom by the same number",
            "draw the whole and shade the parts",
            "find a denominator both numbers divide into",
            "simplify the answer at the end",
        ],
    },
    Topic {
        name: "photosynthesis",
        concepts: &[
            "chlorophyll",
            "the leaf",
            "sunlight",
            "carbon dioxide",
            "glucose",
        ],
        facts: &[
            "plants turn light into chemical energy inside their leaves",
            "chlorophyll absorbs red and blue light and reflects green",
            "the leaf takes in carbon dioxide through tiny pores",
            "oxygen is released as a by product of the process",
            "the sugar a plant makes feeds its growth",
        ],
        steps: &[
            "follow the carbon from the air into the sugar",
            "list what goes in and what comes out",
            "think about where the water enters the plant",
            "sketch a leaf and label its parts",
            "write the word equation step by step",
        ],
    },
    Topic {
        name: "grammar",
        concepts: &[
            "the subject",
            "the verb",
            "a relative clause",
            "the past tense",
            "an adverb",
        ],
        facts: &[
            "the subject and the verb have to agree in number",
            "a comma can separate an introductory phrase from the rest",
            "an adverb tells us how or when something happens",
            "a relative clause adds detail about a noun",
            "irregular verbs change their form in the past tense",
        ],
        steps: &[
            "find the verb before anything else",
            "ask who is doing the action",
            "read the sentence aloud and listen for the pause",
            "underline every noun in the sentence",
            "swap the clause to the front and check the meaning",
        ],
    },
    Topic {
        name: "geography",
        concepts: &[
            "a river delta",
            "the equator",
            "a mountain range",
            "latitude",
            "erosion",
        ],
        facts: &[
            "rivers carry sediment and drop it where they slow down",
            "places near the equator get the most direct sunlight",
            "mountains form where tectonic plates push against each other",
            "latitude measures how far north or south a place lies",
            "wind and water wear rock away over thousands of years",
        ],
        steps: &[
            "find the scale bar on the map",
            "trace the river from its source to the sea",
            "compare the two climate graphs month by month",
            "mark the lines of latitude first",
            "look at the contour lines to judge the slope",
        ],
    },
    Topic {
        name: "programming",
        concepts: &[
            "a loop",
            "a variable",
            "a function",
            "an if statement",
            "a list",
        ],
        facts: &[
            "a loop repeats the same instructions until a condition changes",
            "a variable is a named box that holds a value",
            "a function packages steps so that we can reuse them",
            "an if statement chooses between two paths",
            "a list keeps many values in order under one name",
        ],
        steps: &[
            "trace the program one line at a time",
            "print the variable inside the loop",
            "write the test before the function",
            "check what happens when the list is empty",
            "rename the variable so that it says what it holds",
        ],
    },
    Topic {
        name: "history",
        concepts: &[
            "the printing press",
            "the industrial revolution",
            "a primary source",
            "the ancient city",
            "the trade route",
        ],
        facts: &[
            "the printing press let ideas spread far faster than before",
            "factories drew families from farms into growing towns",
            "a primary source was written by someone who was there",
            "ancient cities grew up along rivers that fed their fields",
            "trade routes carried goods and ideas between distant peoples",
        ],
        steps: &[
            "put the events on a timeline",
            "ask who wrote the source and why",
            "compare two accounts of the same day",
            "look for the cause behind each change",
            "find the date before you read the text",
        ],
    },
    Topic {
        name: "the water cycle",
        concepts: &[
            "evaporation",
            "condensation",
            "the cloud",
            "rainfall",
            "groundwater",
        ],
        facts: &[
            "the sun warms the sea and water rises as vapour",
            "vapour cools high up and condenses into droplets",
            "droplets join until they are heavy enough to fall",
            "rain soaks into the ground and feeds the rivers",
            "the same water goes round the cycle again and again",
        ],
        steps: &[
            "draw the arrows from the sea to the cloud",
            "label where the water changes state",
            "follow one droplet all the way round",
            "name the source of the energy at each stage",
            "explain what happens when the air cools",
        ],
    },
    Topic {
        name: "gravity",
        concepts: &["mass", "weight", "free fall", "an orbit", "air resistance"],
        facts: &[
            "every mass pulls on every other mass",
            "weight is the force of gravity acting on a mass",
            "without air resistance a feather and a stone fall together",
            "the moon keeps falling towards us and keeps missing",
            "gravity gets weaker as objects move further apart",
        ],
        steps: &[
            "draw the forces as arrows on the object",
            "separate the mass from the weight",
            "imagine the same fall without any air",
            "compare the pull at two different distances",
            "write down what stays the same in free fall",
        ],
    },
];

/// The topic only test clips speak about.
pub const TEST_TOPIC: &str = "history";
/// The topic only development clips speak about.
pub const DEV_TOPIC: &str = "gravity";

/// Learners the sentences address.
const NAMES: [&str; 8] = ["Sam", "Maya", "Leo", "Aisha", "Noah", "Priya", "Ben", "Zoe"];

/// Sentence frames per act. `{c}` is a concept, `{f}` a fact, `{s}` a step, `{n}` a name.
fn frames(act: TeachingAct) -> &'static [&'static str] {
    match act {
        TeachingAct::Explain => &EXPLAIN_FRAMES,
        TeachingAct::Praise => &PRAISE_FRAMES,
        TeachingAct::Hint => &HINT_FRAMES,
        TeachingAct::Checkin => &CHECKIN_FRAMES,
        TeachingAct::SlowDown => &SLOW_DOWN_FRAMES,
        TeachingAct::Challenge => &CHALLENGE_FRAMES,
        TeachingAct::Neutral => &NEUTRAL_FRAMES,
        TeachingAct::Unclear => &UNCLEAR_FRAMES,
    }
}

const EXPLAIN_FRAMES: [&str; 15] = [
    "Here is the key idea: {f}.",
    "Think of it this way, {f}.",
    "So {c} matters because {f}.",
    "Let me show you what {c} does.",
    "What this means is that {f}.",
    "Notice that {f}, and that is the whole trick.",
    "The reason is simple: {f}.",
    "Do you see why? Because {f}.",
    "When we talk about {c}, we mean that {f}.",
    "Picture it like this: {f}, so {c} follows.",
    "Remember that {f}!",
    "Here is how {c} works, step by step.",
    "First, {f}; after that you {s}.",
    "It helps to know that {f}.",
    "Why does {c} matter? Because {f}.",
];

const PRAISE_FRAMES: [&str; 15] = [
    "Great work, {n}!",
    "Yes, exactly right!",
    "You got {c} completely right, {n}!",
    "That is a brilliant way to {s}!",
    "Wonderful, you really understand {c} now!",
    "Well done, {n}, that was careful thinking!",
    "Perfect, that is exactly how we {s}!",
    "I love how you explained {c}.",
    "Excellent, {n}, you spotted that {f}!",
    "Fantastic work on {c} today!",
    "You did it, {n}!",
    "That answer about {c} was spot on!",
    "Superb, you remembered that {f}!",
    "Nicely done, you chose to {s}!",
    "Can you see how much better that went, {n}?",
];

const HINT_FRAMES: [&str; 15] = [
    "Try to {s}.",
    "Here is a small clue: {s}.",
    "What if you {s}?",
    "Look again at {c}.",
    "Maybe start with {c}.",
    "A hint: remember that {f}.",
    "Could you {s} first?",
    "Have a look at {c} once more.",
    "One thing that helps is to {s}.",
    "Think about {c} for a moment.",
    "Just a nudge, {n}: {s}.",
    "What do you know about {c}?",
    "Perhaps it helps to {s}.",
    "Check {c} again, {n}.",
    "Here is where to look: {c}.",
];

const CHECKIN_FRAMES: [&str; 15] = [
    "Does that make sense so far?",
    "How are you feeling about {c}?",
    "Is {c} clear to you now, {n}?",
    "Can you tell me what {c} means in your own words?",
    "Shall we go over {c} once more?",
    "Are you with me on {c}?",
    "What part of {c} feels tricky?",
    "Would it help if we {s} together?",
    "Do you want to {s} with me?",
    "How sure are you about {c}, {n}?",
    "Is it clear why {f}?",
    "Shall I explain {c} a different way?",
    "Can you {s} on your own now?",
    "Tell me which part we should look at again, {n}.",
    "Are you comfortable with the idea that {f}?",
];

const SLOW_DOWN_FRAMES: [&str; 15] = [
    "Shall we slow down a little?",
    "Take a breath, {n}, there is no rush.",
    "We can take {c} one small step at a time.",
    "Let us pause and {s} slowly.",
    "It is fine, we have plenty of time for {c}.",
    "Slow down, and just {s}.",
    "No hurry, {n}, we will get there.",
    "Let us calmly go back to {c}.",
    "Take your time to {s}.",
    "Relax, {c} is easier than it looks.",
    "One thing at a time: first {s}.",
    "Let us breathe and look at {c} again.",
    "Easy does it, {n}.",
    "We will go gently through {c}.",
    "Just stay calm and {s}.",
];

const CHALLENGE_FRAMES: [&str; 15] = [
    "Now you try to {s}!",
    "Can you prove that {f}?",
    "Here is a harder one: {s} without help.",
    "Go on, {n}, {s} right now!",
    "Show me why {f}.",
    "What happens to {c} if we change it?",
    "Try it yourself: {s}!",
    "Explain {c} to me, {n}.",
    "I bet you can {s} in one go!",
    "Push yourself: {s} faster this time!",
    "Could you teach {c} to a friend?",
    "Your turn to {s}.",
    "Now predict what {c} will do.",
    "Go further: why is it that {f}?",
    "Prove it, {n}: {s}!",
];

const NEUTRAL_FRAMES: [&str; 15] = [
    "Okay, let us continue with {c}.",
    "Next we look at {c}.",
    "We said that {f}.",
    "Now we will {s}.",
    "The next part is about {c}.",
    "Alright, {n}, on to {c}.",
    "That brings us to {c}.",
    "So far we know that {f}.",
    "Let us {s} next.",
    "The lesson today is about {c}.",
    "Ready to move on to {c}?",
    "We will {s} after this.",
    "In this part, {f}.",
    "Right, back to {c}.",
    "The book says that {f}.",
];

const UNCLEAR_FRAMES: [&str; 15] = [
    "Hmm, I am not sure what you meant.",
    "Sorry, {n}, could you say that again?",
    "Did you mean {c}, or something else?",
    "I did not quite catch that.",
    "Wait, are you asking about {c}?",
    "Could you repeat the part about {c}?",
    "I am a little lost, {n}, say it another way?",
    "Was that about {c} or about something different?",
    "Sorry, which step do you mean?",
    "Hmm, do you want to {s}?",
    "I am not sure I follow, {n}.",
    "Can you point to the part you mean?",
    "Did you say that {f}?",
    "Um, tell me once more what you tried.",
    "Was your question about {c}?",
];

/// Short openers that paraphrase a frame's start (the first is none).
const OPENERS: [&str; 5] = ["", "So, ", "Okay, ", "Now, ", "Well, "];

/// The split a sentence frame belongs to: of each act's frames, the fourth of every five is
/// for development and the fifth for test.
pub fn frame_split(index: usize) -> Split {
    match index % 5 {
        3 => Split::Dev,
        4 => Split::Test,
        _ => Split::Train,
    }
}

/// The topics a split's clips talk about: training the six shared ones, development those
/// and [`DEV_TOPIC`], test those and [`TEST_TOPIC`].
pub fn split_topics(split: Split) -> Vec<&'static Topic> {
    TOPICS
        .iter()
        .filter(|t| match split {
            Split::Train => t.name != TEST_TOPIC && t.name != DEV_TOPIC,
            Split::Dev => t.name != TEST_TOPIC,
            Split::Test => t.name != DEV_TOPIC,
        })
        .collect()
}

/// A composed sentence and where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Sentence {
    /// The words as spoken.
    pub text: String,
    /// The act's frame it was made from.
    pub frame: usize,
}

/// One sentence of `act` about `topic` from a frame of `split`.
pub fn sentence(act: TeachingAct, topic: &Topic, split: Split, rng: &mut Rng) -> Sentence {
    let frames = frames(act);
    let allowed: Vec<usize> = (0..frames.len())
        .filter(|&i| frame_split(i) == split)
        .collect();
    let frame = allowed[rng.below(allowed.len())];
    let mut pick = |items: &[&'static str]| items[rng.below(items.len())];
    let body = frames[frame]
        .replace("{c}", pick(topic.concepts))
        .replace("{f}", pick(topic.facts))
        .replace("{s}", pick(topic.steps))
        .replace("{n}", pick(&NAMES));
    let opener = if rng.unit() < 0.3 {
        OPENERS[1 + rng.below(OPENERS.len() - 1)]
    } else {
        OPENERS[0]
    };
    let text = if opener.is_empty() {
        capitalise(&body)
    } else {
        format!("{opener}{}", lower_first(&body))
    };
    Sentence { text, frame }
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map(|f| f.to_uppercase().chain(c).collect())
        .unwrap_or_default()
}

/// Lowers the first letter unless the sentence starts with a name or "I".
fn lower_first(s: &str) -> String {
    let first = s.split([' ', ',']).next().unwrap_or("");
    if NAMES.contains(&first) || first == "I" {
        return s.to_string();
    }
    let mut c = s.chars();
    c.next()
        .map(|f| f.to_lowercase().chain(c).collect())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn every_act_has_at_least_five_hundred_distinct_sentences_of_every_form() {
        let mut rng = Rng::new(3);
        for act in TeachingAct::ALL {
            let mut seen = HashSet::new();
            let mut forms = HashSet::new();
            for split in [Split::Train, Split::Dev, Split::Test] {
                for topic in split_topics(split) {
                    for _ in 0..400 {
                        let s = sentence(act, topic, split, &mut rng);
                        let words = s.text.split_whitespace().count();
                        assert!((3..=40).contains(&words), "{act:?}: {}", s.text);
                        forms.insert(s.text.chars().last().unwrap());
                        seen.insert(s.text);
                    }
                }
            }
            assert!(seen.len() >= 500, "{act:?}: {} distinct", seen.len());
            assert!(forms.len() >= 2, "{act:?}: forms {forms:?}");
        }
        let all: HashSet<char> = TeachingAct::ALL
            .iter()
            .flat_map(|&a| frames(a).iter().map(|f| f.chars().last().unwrap()))
            .collect();
        assert_eq!(all, HashSet::from(['.', '?', '!']));
    }

    #[test]
    fn test_sentences_come_from_frames_and_topics_no_training_clip_uses() {
        let mut rng = Rng::new(9);
        let train_topics: Vec<&str> = split_topics(Split::Train).iter().map(|t| t.name).collect();
        assert!(!train_topics.contains(&TEST_TOPIC) && !train_topics.contains(&DEV_TOPIC));
        assert!(
            split_topics(Split::Test)
                .iter()
                .any(|t| t.name == TEST_TOPIC)
        );
        for act in TeachingAct::ALL {
            let mut train = HashSet::new();
            for topic in split_topics(Split::Train) {
                for _ in 0..200 {
                    let s = sentence(act, topic, Split::Train, &mut rng);
                    assert_eq!(frame_split(s.frame), Split::Train);
                    train.insert(s.text);
                }
            }
            for topic in split_topics(Split::Test) {
                for _ in 0..50 {
                    let s = sentence(act, topic, Split::Test, &mut rng);
                    assert_eq!(frame_split(s.frame), Split::Test);
                    assert!(!train.contains(&s.text), "{}", s.text);
                }
            }
        }
    }
}
