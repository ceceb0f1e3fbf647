//! The control-message decoder on arbitrary bytes: never panics, never
//! allocates past the codec's limit, and what it accepts encodes back to a
//! message that decodes to the same thing.
#![no_main]

use ibri_proto::codec::{decode_request, decode_response, encode_request, encode_response};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|bytes: &[u8]| {
    if let Ok(request) = decode_request(bytes) {
        // Bytes, not values: NaN coordinates are legal input and not equal to themselves.
        let once = encode_request(&request);
        let twice = encode_request(&decode_request(&once).expect("re-encoded request decodes"));
        assert_eq!(once, twice);
    }
    if let Ok(response) = decode_response(bytes) {
        let once = encode_response(&response);
        let twice = encode_response(&decode_response(&once).expect("re-encoded response decodes"));
        assert_eq!(once, twice);
    }
});
