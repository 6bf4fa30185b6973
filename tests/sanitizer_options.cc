// Sanitizer defaults for every test binary and the ddq program (linked in only when
// DDQ_SANITIZE is on). Fast DDS 2.9 (Debian's libfastrtps) deletes an RTPSReader through a
// base of another size when a DataReader is destroyed (RTPSReader::~RTPSReader), which
// AddressSanitizer reports as new-delete-type-mismatch. That is the library's, not ours, and
// harmless with glibc's allocator; every other ASan check stays on.
extern "C" const char* __asan_default_options() { return "new_delete_type_mismatch=0"; }
