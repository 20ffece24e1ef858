def test_written_files_follow_the_umask(tmp_path):
    import os

    from swarmphys.report import write_report

    old = os.umask(0o022)
    try:
        write_report({"a": 1}, tmp_path / "r.json")
    finally:
        os.umask(old)
    assert (tmp_path / "r.json").stat().st_mode & 0o777 == 0o644
