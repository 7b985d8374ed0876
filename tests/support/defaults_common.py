"""What the defaults tests of the tiers share (tests/unit, tests/integration, tests/validation)."""



SHORT = {"chaff": {"count": 50}, "time": {"duration_s": 0.01, "output_interval_s": 0.01},
         "cameras": []}


SHORT_SET = ["chaff.count=50", "time.duration_s=0.01", "time.output_interval_s=0.01", "cameras=[]"]
