//! The errors of reading (BVH, ASF/AMC), concatenating and writing BVH.
//!
//! Every problem with the text of a file names the file and the 1-based line, so a message
//! reads like `16_15.bvh:503: motion line has 95 numbers, expected 96`.

/// Everything that can go wrong in this crate. All variants but [`MocapError::Io`] are bad
/// input (a malformed file, an impossible setting, an inconsistent skeleton).
#[derive(Debug, thiserror::Error)]
pub enum MocapError {
    // ----- reading the file ---------------------------------------------------------------
    #[error("{path}: cannot read: {error}")]
    Io { path: String, error: std::io::Error },
    /// `size` is the file's size, or `limit + 1` for a stream or device (read up to there).
    #[error("{file}: file is over the {limit}-byte limit for input files (at least {size} bytes)")]
    FileTooLarge { file: String, size: u64, limit: u64 },
    #[error("{file}: file is empty")]
    Empty { file: String },
    #[error("{file}: file is UTF-16 text; BVH must be ASCII/UTF-8 (re-save it as UTF-8)")]
    Utf16 { file: String },
    #[error("{file}:{line}: not UTF-8 text (binary data or another encoding)")]
    NotUtf8 { file: String, line: usize },
    #[error(
        "{file}: lines end in a bare carriage return (old Mac style); BVH lines end in LF or CRLF"
    )]
    CrLineEndings { file: String },
    #[error("{file}:{line}: binary data (a NUL byte) in the text")]
    BinaryData { file: String, line: usize },

    // ----- hierarchy ----------------------------------------------------------------------
    #[error("{file}:{line}: expected `HIERARCHY` alone on the first line, found `{found}`")]
    ExpectedHierarchy { file: String, line: usize, found: String },
    #[error("{file}:{line}: unknown keyword `{found}` (expected {expected})")]
    UnknownKeyword { file: String, line: usize, found: String, expected: &'static str },
    #[error("{file}:{line}: `{keyword}` without a joint name")]
    MissingName { file: String, line: usize, keyword: &'static str },
    #[error("{file}:{line}: joint name `{name}` {reason}")]
    BadName { file: String, line: usize, name: String, reason: &'static str },
    #[error("{file}:{line}: joint name `{name}` is already used on line {first_line}")]
    DuplicateJoint { file: String, line: usize, name: String, first_line: usize },
    #[error("{file}:{line}: `End` must be followed by `Site` (`End Site`)")]
    EndWithoutSite { file: String, line: usize },
    #[error("{file}:{line}: expected `{{` on a line of its own, found `{found}`")]
    ExpectedOpenBrace { file: String, line: usize, found: String },
    #[error("{file}:{line}: second ROOT: a BVH file holds one skeleton")]
    SecondRoot { file: String, line: usize },
    #[error("{file}:{line}: {what} in joint `{joint}`")]
    Misplaced { file: String, line: usize, what: &'static str, joint: String },
    #[error("{file}:{line}: joint `{joint}` has no OFFSET")]
    MissingOffset { file: String, line: usize, joint: String },
    #[error("{file}:{line}: OFFSET needs exactly 3 numbers, found {found}")]
    OffsetCount { file: String, line: usize, found: usize },
    #[error("{file}:{line}: `CHANNELS` needs a channel count, found `{found}`")]
    BadChannelCount { file: String, line: usize, found: String },
    #[error("{file}:{line}: `CHANNELS {declared}` is followed by {found} channel names")]
    ChannelCountMismatch { file: String, line: usize, declared: usize, found: usize },
    #[error("{file}:{line}: unknown channel `{name}` (expected Xposition, Yposition, Zposition, Xrotation, Yrotation or Zrotation, in any case)")]
    UnknownChannel { file: String, line: usize, name: String },
    #[error("{file}:{line}: channel {channel} is listed twice for joint `{joint}`")]
    DuplicateChannel { file: String, line: usize, joint: String, channel: &'static str },
    #[error("{file}:{line}: joint `{joint}` has no child joints and no End Site")]
    LeafWithoutEndSite { file: String, line: usize, joint: String },
    #[error("{file}:{line}: joint `{joint}` has both an End Site and child joints")]
    EndSiteWithChildren { file: String, line: usize, joint: String },
    #[error(
        "{file}:{line}: file ends inside the hierarchy (joint `{joint}` is not closed by `}}`)"
    )]
    TruncatedHierarchy { file: String, line: usize, joint: String },
    #[error("{file}:{line}: `MOTION` inside the hierarchy: joint `{joint}` is not closed by `}}`")]
    UnclosedJoint { file: String, line: usize, joint: String },
    #[error("{file}:{line}: hierarchy nested more than {limit} joints deep")]
    TooDeep { file: String, line: usize, limit: usize },
    #[error("{file}:{line}: more than {limit} joints")]
    TooManyJoints { file: String, line: usize, limit: usize },
    #[error("{file}:{line}: more than {limit} channels")]
    TooManyChannels { file: String, line: usize, limit: usize },
    #[error("{file}:{line}: the skeleton has no channels, so there is no motion")]
    NoChannels { file: String, line: usize },

    // ----- motion header ------------------------------------------------------------------
    #[error("{file}:{line}: expected `MOTION` after the hierarchy, found {found}")]
    MissingMotion { file: String, line: usize, found: String },
    #[error("{file}:{line}: expected `Frames: <count>`, found `{found}`")]
    BadFramesLine { file: String, line: usize, found: String },
    #[error("{file}:{line}: `Frames: {frames}` cannot fit: the rest of the file is {bytes_left} bytes and each frame of {channels} channels needs at least {per_frame}")]
    FramesTooLarge {
        file: String,
        line: usize,
        frames: String,
        channels: usize,
        per_frame: usize,
        bytes_left: usize,
    },
    #[error("{file}:{line}: `Frames: 0`: the clip has no frames")]
    NoFrames { file: String, line: usize },
    /// `found` is quoted by its maker (`the end of the file` is not a quote).
    #[error("{file}:{line}: expected `Frame Time: <seconds>`, found {found}")]
    BadFrameTimeLine { file: String, line: usize, found: String },
    #[error(
        "{file}:{line}: frame time `{value}` is not a number of seconds from 0.000001 to 3600"
    )]
    BadFrameTime { file: String, line: usize, value: String },

    // ----- numbers and motion lines -------------------------------------------------------
    #[error("{file}:{line}: `{token}` (number {index} on the line) is not a number")]
    InvalidNumber { file: String, line: usize, index: usize, token: String },
    #[error("{file}:{line}: `{token}` (number {index} on the line) is not finite")]
    NonFinite { file: String, line: usize, index: usize, token: String },
    #[error("{file}:{line}: `{token}` (number {index} on the line) uses a comma; BVH numbers use `.` as the decimal point and spaces between numbers")]
    CommaDecimal { file: String, line: usize, index: usize, token: String },
    #[error("{file}:{line}: motion line has {found} numbers, expected {expected}")]
    WrongNumberCount { file: String, line: usize, found: usize, expected: usize },
    #[error("{file}:{line}: empty line inside the motion data")]
    EmptyMotionLine { file: String, line: usize },
    #[error("{file}:{line}: file ends after {found} motion lines, `Frames:` says {expected}")]
    TruncatedMotion { file: String, line: usize, found: usize, expected: usize },
    #[error("{file}:{line}: more motion lines than the {expected} that `Frames:` announces")]
    ExtraMotionLines { file: String, line: usize, expected: usize },

    // ----- ASF/AMC (Acclaim) files --------------------------------------------------------
    #[error("{file}:{line}: {message}")]
    AcclaimSyntax { file: String, line: usize, message: String },
    #[error("{file}:{line}: unknown {context} `{found}` (expected {expected})")]
    AcclaimKeyword {
        file: String,
        line: usize,
        context: &'static str,
        found: String,
        expected: &'static str,
    },
    #[error("{file}: no `{section}` section")]
    AcclaimMissingSection { file: String, section: &'static str },
    #[error("{file}:{line}: {what} needs {expected} numbers, found {found}")]
    AcclaimValueCount { file: String, line: usize, what: String, expected: usize, found: usize },
    #[error("{file}:{line}: unknown bone `{name}` (not defined in {asf})")]
    UnknownBone { file: String, line: usize, name: String, asf: String },
    #[error("{file}:{line}: bone `{name}` is already defined on line {first_line}")]
    DuplicateBone { file: String, line: usize, name: String, first_line: usize },
    #[error("{file}:{line}: bone `{name}` has no parent in `:hierarchy`")]
    BoneWithoutParent { file: String, line: usize, name: String },
    #[error("{file}:{line}: bone `{name}` is already a child of `{parent}` (line {first_line}); a bone has one parent")]
    SecondParent { file: String, line: usize, name: String, parent: String, first_line: usize },
    #[error("{file}:{line}: bone `{name}` is its own ancestor: `:hierarchy` has a cycle that does not reach `root`")]
    HierarchyCycle { file: String, line: usize, name: String },
    #[error("{file}:{line}: dof `{dof}` of bone `{bone}` is not supported ({why})")]
    UnsupportedDof { file: String, line: usize, bone: String, dof: String, why: &'static str },
    #[error("{file}:{line}: frame number `{found}` out of sequence, expected {expected}")]
    FrameOutOfSequence { file: String, line: usize, found: String, expected: String },
    #[error("{file}:{line}: frame {frame} has no line for bone `{bone}`")]
    MissingBoneInFrame { file: String, line: usize, frame: u64, bone: String },
    #[error(
        "{file}:{line}: bone `{bone}` appears twice in frame {frame} (first on line {first_line})"
    )]
    DuplicateBoneInFrame { file: String, line: usize, frame: u64, bone: String, first_line: usize },
    #[error("{file}: no frames (an AMC file lists a frame number, then one line per bone)")]
    NoAmcFrames { file: String },

    // ----- skeleton and settings ----------------------------------------------------------
    #[error(
        "{file}: rest-pose height {height} is not positive (the skeleton is flat along its up \
         axis, {up})"
    )]
    ZeroHeight { file: String, height: f64, up: reseq_artifacts::Up },
    #[error("{file}: cannot drop {drop} lead-in frames from a clip of {frames}")]
    LeadInTooLong { file: String, drop: usize, frames: usize },
    #[error("invalid setting: {0}")]
    Setting(#[from] reseq_artifacts::InvalidSetting),

    // ----- the bvh_anim cross-check -------------------------------------------------------
    #[error("{file}: the BVH parser bvh_anim panicked on text the validator accepted: {message}")]
    BackendPanic { file: String, message: String },
    #[error("{file}: the BVH parser bvh_anim rejected text the validator accepted: {message}")]
    BackendError { file: String, message: String },
    #[error("{file}: the BVH parser bvh_anim disagrees with the validator: {what}")]
    BackendMismatch { file: String, what: String },

    // ----- concatenation ------------------------------------------------------------------
    #[error("nothing to concatenate")]
    ConcatEmpty,
    #[error("cannot concatenate {other} with {first}: {what}")]
    ConcatMismatch { first: String, other: String, what: String },

    // ----- writing ------------------------------------------------------------------------
    #[error("cannot write BVH: {0}")]
    Write(String),
}

impl MocapError {
    /// True for a failure to read a file; every other error is bad input.
    pub fn is_io(&self) -> bool {
        matches!(self, MocapError::Io { .. })
    }
}
