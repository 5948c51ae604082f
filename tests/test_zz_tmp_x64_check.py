import jax

def test_x64_is_off_again():
    assert not jax.config.jax_enable_x64
