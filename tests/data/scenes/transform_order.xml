<scene version="3.0.0">
    <!-- translate first, then rotate 90° about z: the rectangle's (1,1,0) corner goes to (-1, 3, 0). -->
    <shape type="rectangle" id="tr">
        <transform name="to_world">
            <translate x="2"/>
            <rotate z="1" angle="90"/>
        </transform>
    </shape>
    <!-- rotate first, then translate: (1,1,0) → (-1,1,0) → (1,1,0). -->
    <shape type="rectangle" id="rt">
        <transform name="to_world">
            <rotate value="0, 0, 1" angle="90"/>
            <translate value="2, 0, 0"/>
        </transform>
    </shape>
    <!-- scale (2, 3, 1), then a row-major matrix that translates by (0, 0, 5). -->
    <shape type="rectangle" id="sm">
        <transform name="to_world">
            <scale x="2" y="3"/>
            <matrix value="1 0 0 0  0 1 0 0  0 0 1 5  0 0 0 1"/>
        </transform>
    </shape>
    <shape type="rectangle" id="m9">
        <transform name="to_world">
            <matrix value="0 -1 0  1 0 0  0 0 1"/>
        </transform>
    </shape>
</scene>
